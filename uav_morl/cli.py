"""``uav-morl``: the project's command line.

A user error — a bad parameter file or option, a checkpoint that does not fit the scenario or lacks a key, a bad
``ROS_DOMAIN_ID`` or ``CYCLONEDDS_URI``, a file that is not there — is one line on stderr naming what is wrong and
what is allowed, and exit status 2 (:class:`uav_morl.UserError`); anything else is a bug and keeps its traceback.
A command that fails leaves no partial output file behind.
"""

import argparse
import math
import os
import sys
import time
from pathlib import Path

from uav_morl import UserError
from uav_morl.scenario import DEFAULT_SCENARIO_FILE, PARAMS_DIR


def _cmd_city(args: argparse.Namespace) -> int:
    import numpy as np

    from uav_morl.scenario import Scenario
    from uav_morl.sim.city import City
    from uav_morl.sim.env import HarvestEnv
    from uav_morl.sim.render import save_map
    from uav_morl.sim.world import World

    scenario = Scenario.load(args.params)
    city = City.generate(args.seed, (scenario.area_x, scenario.area_y))
    out = Path(args.out) if args.out else scenario.city_path
    out.parent.mkdir(parents=True, exist_ok=True)
    unchanged = out.exists() and np.array_equal(City.load(out).heights, city.heights)
    if not unchanged:   # rewriting identical heights would still change the file's bytes (zip timestamps),
        city.save(out)  # and with them the scenario fingerprint that checkpoints carry
    world = World.build(scenario.replace(city_file=str(out.resolve())), city)
    env = HarvestEnv(world=world)
    env.reset(seed=args.placement_seed)
    png = save_map(out.with_suffix(".png"), world, env.device_positions(),
                   title=f"city seed {args.seed}: {len(city.buildings())} buildings, "
                         f"{city.free_mask.mean():.0%} free; devices of placement seed {args.placement_seed}")
    print(f"{'kept' if unchanged else 'wrote'} {out} ({city.shape[0]}x{city.shape[1]} cells of 5 m, heights "
          f"{city.heights[city.heights > 0].min():.0f}-{city.heights.max():.0f} m) and {png}")
    return 0


SHIPPED_POLICY = Path(__file__).resolve().parent.parent / "params" / "policies" / "mosac_tau" / "policy.pt"
SHIPPED_GENERALIST = SHIPPED_POLICY.parent.parent / "mosac_tau_generalist" / "policy.pt"


def _cmd_demo(args: argparse.Namespace) -> int:
    from uav_morl.console import make_console
    from uav_morl.drivers.demo import run_demo

    return run_demo(args.out, args.policy, args.seed, args.switch_step, args.placements, make_console(),
                    params=args.params, generalist=args.generalist or None, other_params=args.other_params or None)


def _beside_config(config_path: Path, name: str) -> Path:
    """A file a training config names (its scenario, its family), relative to the config's folder."""
    path = Path(name)
    return path if path.is_absolute() else config_path.parent / path


def _scenario_of_config(config_path: Path, cfg):
    """The scenario a training config names."""
    from uav_morl.scenario import Scenario

    return Scenario.load(_beside_config(config_path, cfg.scenario))


def _cmd_train(args: argparse.Namespace) -> int:
    from uav_morl.drivers.training import train
    from uav_morl.learn.config import TrainConfig

    config_path = Path(args.config)
    cfg = TrainConfig.load(config_path)
    overrides = {key: value for key, value in (("total_steps", args.total_steps), ("seed", args.seed),
                                               ("threads", args.threads), ("precision", args.precision))
                 if value is not None}
    if overrides:       # the run folder's config.yaml records the parameters as run
        cfg = TrainConfig.from_mapping({**cfg.parameters(), **overrides})
    scenario = _scenario_of_config(config_path, cfg)
    family = None
    if cfg.family:
        if args.from_bags:
            print(f"training parameter 'family' = {cfg.family!r}: a family trains online only", file=sys.stderr)
            return 2
        from uav_morl.sim.family import Family
        family = Family.load(_beside_config(config_path, cfg.family))
    if args.from_bags and (Path(args.out) / "metrics.csv").exists():
        print(f"{args.out} already holds a run; offline training does not resume (the replay is rebuilt from "
              f"the bags): use a new --out", file=sys.stderr)
        return 2
    if cfg.start_from and args.from_bags:
        print(f"training parameter 'start_from' = {cfg.start_from!r}: a run from bags starts from fresh weights",
              file=sys.stderr)
        return 2
    start_from = _beside_config(config_path, cfg.start_from) if cfg.start_from else None
    trainer = train(cfg, scenario, args.out, resume=not args.no_resume, snapshots=args.snapshots,
                    bags=args.from_bags, show_progress=not args.quiet, family=family, start_from=start_from)
    out = Path(args.out)
    if args.from_bags:
        print(f"trained {cfg.name} offline from {trainer.source['transitions']:,} transitions to "
              f"{trainer.progress.updates:,} updates ({trainer.progress.wall_s / 60:.1f} min); policy: "
              f"{out / 'policy.pt'}, metrics: {out / 'metrics.csv'}")
        return 0
    print(f"trained {cfg.name} to {trainer.progress.step:,} steps ({trainer.progress.updates:,} updates, "
          f"{trainer.progress.wall_s / 60:.1f} min); policy: {out / 'policy.pt'}, metrics: {out / 'metrics.csv'}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from uav_morl.drivers.checkpoint_report import evaluate_checkpoint

    evaluate_checkpoint(args.checkpoint, args.out, params=args.params, placements=args.placements,
                        trajectory_seed=args.seed, seed_base=args.seed_base, planner=args.planner,
                        homing=args.homing)
    return 0


def _cmd_select(args: argparse.Namespace) -> int:
    from uav_morl.console import make_console
    from uav_morl.drivers.selection import Targets, judge, selection_table, snapshots_of, write_selection
    from uav_morl.scenario import Scenario
    from uav_morl.sim.world import world_for

    targets = Targets(args.data_target, args.battery_target)
    world = world_for(Scenario.load(args.params))
    candidates = judge(world, snapshots_of(args.runs), args.placements, args.seed_base, show_progress=not args.quiet)
    chosen = write_selection(args.out, candidates, targets, args.placements, args.seed_base)
    console = make_console()
    console.print(selection_table(candidates, targets))
    console.print(f"selected {chosen.path} (step {chosen.step:,}, {chosen.targets_met(targets)} of 3 targets on "
                  f"{args.placements} validation placements, seeds {args.seed_base}+); copied to "
                  f"{Path(args.out) / 'policy.pt'}; every candidate in {Path(args.out) / 'selection.csv'}")
    return 0


def _cmd_average(args: argparse.Namespace) -> int:
    from uav_morl.drivers.averaging import average_run

    try:
        payload = average_run(args.run, args.out, args.first_step, args.last_step)
    except ValueError as err:                      # no snapshot in the window, or snapshots of different runs
        print(err, file=sys.stderr)
        return 2
    window = payload["meta"]["averaged"]
    print(f"averaged {window['snapshots']} snapshots of {args.run} (steps {window['first_step']:,}–"
          f"{window['last_step']:,}) into {args.out}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from uav_morl.learn.onnx_export import ExportMismatch, export_onnx
    from uav_morl.scenario import Scenario
    from uav_morl.sim.world import world_for

    try:
        done = export_onnx(args.onnx, args.out, world_for(Scenario.load(args.params)), args.samples, args.seed)
    except ExportMismatch as err:
        print(err, file=sys.stderr)
        return 1
    except (ImportError, FileNotFoundError, ValueError) as err:   # no onnx package; no checkpoint, or not one
                                                                  # for the scenario of --params
        print(err, file=sys.stderr)
        return 2
    print(f"exported {args.onnx} to {done.path} ({done.path.stat().st_size / 1024:.0f} KiB, {done.seconds:.1f} s); "
          f"checked against the torch policy: {done.agreement.summary()}")
    return 0


COMPARISON_DEFAULTS = {"seeds": [[0]], "steps": 20_000, "placements": 5, "threads": 1,
                       "params": str(DEFAULT_SCENARIO_FILE)}
"""compare/sweep options a restore or a report takes from the comparison's folder when they are not given."""


def _fill_comparison_options(args: argparse.Namespace) -> None:
    """With --restore or --report, what is not given on the command line is what ``comparison.json`` in --out
    says (what is given must agree with it: compare refuses otherwise, naming the difference); else the defaults."""
    import json

    from uav_morl.drivers.compare import ALGORITHMS, DEFAULT_ALGORITHMS, SPEC_FILE
    saved_path = Path(args.out) / SPEC_FILE
    if (args.restore or args.report or args.rerun) and saved_path.exists():
        saved = json.loads(saved_path.read_text())
        seconds = lambda key: None if saved.get(key) is None else saved[key] / 60.0      # noqa: E731
        taken = {"algorithms": [key if key in ALGORITHMS else path for key, path in saved["learners"].items()],
                 "seeds": [saved["seeds"]], "steps": saved["steps"], "placements": saved["placements"],
                 "threads": saved["threads"], "params": saved["scenario"], "eval_every": saved["eval_every"],
                 "minutes": seconds("seconds"), "eval_minutes": seconds("eval_seconds")}
    else:
        taken = {**COMPARISON_DEFAULTS, "algorithms": list(DEFAULT_ALGORITHMS)}
    for key, value in taken.items():
        if getattr(args, key, None) is None:
            setattr(args, key, value)


def _cmd_compare(args: argparse.Namespace) -> int:
    from uav_morl.console import make_console
    from uav_morl.drivers.compare import compare
    from uav_morl.drivers.tuning import ExperimentStopped
    from uav_morl.scenario import Scenario
    from uav_morl.sim.world import world_for

    console = make_console()
    _fill_comparison_options(args)
    scenario = Scenario.load(args.params)
    seeds = list(dict.fromkeys(seed for group in args.seeds for seed in group))
    minutes = lambda value: None if value is None else value * 60.0        # noqa: E731
    try:
        summary = compare(world_for(scenario), args.algorithms, args.steps, seeds, args.eval_every, args.placements,
                          args.out, Path(args.params).parent, planner=not args.no_planner, log=console.print,
                          show_progress=not args.quiet, seconds=minutes(args.minutes),
                          eval_seconds=minutes(args.eval_minutes), threads=args.threads, address=args.address,
                          concurrency=args.concurrency, restore=args.restore, scenario_file=args.params,
                          report_only=args.report, rerun=args.rerun)
    except ExperimentStopped as err:                 # neither the user's doing nor a bug here: one line, status 1
        print(f"uav-morl {args.command}: {err}", file=sys.stderr)
        return 1
    console.print((Path(args.out) / "table.md").read_text())
    console.print(f"{args.command}: {summary['wall_s'] / 60:.1f} min; wrote {args.out}/table.md, table.csv, curves.csv, "
                  f"fronts.csv, fig1_learning_curves.png, fig2_fronts.png")
    return 1 if summary["failures"] else 0


def _cmd_collect(args: argparse.Namespace) -> int:
    from uav_morl.drivers.collect import bag_path, behaviour, collect
    from uav_morl.scenario import Scenario
    from uav_morl.sim.world import world_for

    if args.preference is not None and sum(args.preference) <= 0:
        raise UsageError(f"collect --preference W_DATA W_ENERGY: two finite numbers ≥ 0 with a positive sum, got "
                         f"{args.preference[0]:g} {args.preference[1]:g}")
    scenario = Scenario.load(args.params)
    act = behaviour(args.policy, scenario, greedy=args.greedy, temperature=args.temperature, seed=args.seed)
    final = bag_path(args.out, args.seed)
    partial = final.with_name(f".{final.name}.{os.getpid()}.partial.mcap")
    try:                                          # written beside its place, moved there once complete
        r = collect(world_for(scenario), act, args.episodes, partial, num_envs=args.num_envs, seed=args.seed,
                    preference=args.preference, lean=args.lean)
        os.replace(partial, final)
    finally:
        partial.unlink(missing_ok=True)
    r["path"] = str(final)
    print(f"wrote {r['path']}: {r['missions']:,} missions, {r['slots']:,} slots, {r['messages']:,} messages in "
          f"{r['seconds']:.1f} s ({r['slots'] / r['seconds']:,.0f} slots/s)")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from uav_morl.rerun.recording import replay
    from uav_morl.scenario import Scenario

    if not args.save and not args.spawn:
        args.save = str(Path(args.bag).with_suffix(".rrd"))
    damage: list = []
    counts = replay(args.bag, Scenario.load(args.params), save=args.save, spawn=args.spawn, damage=damage)
    for d in damage:
        print(f"warning: {d}; replayed up to there", file=sys.stderr)
    if counts["refused"]:
        print(f"warning: {counts['refused']:,} message(s) skipped (first: {counts['refusals'][0]})", file=sys.stderr)
    where = f"wrote {args.save}" if args.save else "sent to the viewer"
    print(f"{where}: {counts['missions']} mission(s), {counts['slots']:,} slots, {counts['buildings']} buildings"
          + (f"; open it with: rerun {args.save}" if args.save else ""))
    return 0


def _named_policy(text: str) -> tuple[str, str]:
    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise argparse.ArgumentTypeError(f"a policy as NAME=PATH, got {text[:80]!r}")
    if not Path(path).exists():
        raise argparse.ArgumentTypeError(f"policy {name!r}: {path[:200]!r} not found")
    return name, path


def _cmd_across(args: argparse.Namespace) -> int:
    from uav_morl.drivers.across_scenarios import across, choose, scenarios, write
    from uav_morl.scenario import Scenario

    sweep = scenarios(Scenario.load(args.params), args.ks, args.city_seeds, args.batteries)
    rows, skipped = across(dict(args.policy), sweep, args.placements, args.seed_base, homing=args.homing)
    for what, why in skipped.items():
        print(f"left out {what}: {why}")
    params = Path(args.params).resolve()
    run = {"policies": dict(args.policy),
           "params": str(params.relative_to(Path.cwd()) if params.is_relative_to(Path.cwd()) else params),
           "ks": args.ks, "city_seeds": args.city_seeds, "batteries": args.batteries, "placements": args.placements,
           "seed_base": args.seed_base, "homing": args.homing}
    title = (f"{', '.join(n for n, _ in args.policy)}: {args.placements} placements (seeds {args.seed_base}+) a "
             f"scenario" + (", homing" if args.homing else ""))
    paths = write(args.out, rows, skipped, title, run)
    if args.choose:
        chosen, scores = choose(args.out, rows, dict(args.policy))
        print("scores (mean of the mean-front HV ratio and the data ratio): "
              + ", ".join(f"{n} {v:.4f}" for n, v in sorted(scores.items(), key=lambda item: -item[1])))
        paths += [Path(args.out) / "choice.json", Path(args.out) / "policy.pt"]
        print(f"chose {chosen}: copied to {Path(args.out) / 'policy.pt'}")
    print("wrote " + ", ".join(map(str, paths)))
    return 0


def _cmd_gaps(args: argparse.Namespace) -> int:
    from uav_morl.drivers.gaps import gaps, write
    from uav_morl.scenario import Scenario

    result = gaps(args.checkpoint, Scenario.load(args.params), args.placements, args.seed_base, slack=args.slack,
                  homing=args.homing)
    ends, missed = result["data_end"], result["naive_points_missed"]
    print(f"data at w = (1, 0): {ends['policy']:.1%} (planner {ends['planner']:.1%})")
    for w, h in result["way_home"].items():
        print(f"w = ({w}): {h['emptied']} of {args.placements} missions empty every buffer; {h['detours']} spend more "
              f"than {args.slack:g} battery beyond the shortest route home (at most {h['most_extra']:g})")
    print(f"placements whose own front misses a Naive point: {missed['placements']} of {args.placements}")
    print(f"wrote {write(args.out, result)}")
    return 0


def _cmd_planner(args: argparse.Namespace) -> int:
    import csv

    from uav_morl.console import make_console
    from uav_morl.references.naive import evaluate_naive
    from uav_morl.evaluation.figures import front_figure
    from uav_morl.references.planner import evaluate_planner
    from uav_morl.scenario import Scenario
    from uav_morl.sim.world import world_for

    console = make_console()
    world = world_for(Scenario.load(args.params))
    console.print(f"planning {args.placements} held-out placements (seeds {args.seed_base}+), every ordered subset "
                  f"of the {world.scenario.num_devices} devices ...")
    planner = evaluate_planner(world, placements=args.placements, seed_base=args.seed_base)
    naive = evaluate_naive(world, placements=args.placements, seed_base=args.seed_base)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "planner_front.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["w_data", "w_energy", "data_fraction", "battery_fraction", "data", "battery"])
        for w, r, d, b in zip(planner.weights, planner.returns, planner.data, planner.battery):
            writer.writerow([f"{w[0]:.2f}", f"{w[1]:.2f}", f"{r[0]:.6f}", f"{-r[1]:.6f}", f"{d:.1f}", f"{b:.1f}"])
    png = front_figure(out / "planner_front.png", [planner, naive], "Planner (full knowledge) beside Naive")
    for r in (planner, naive):
        console.print(f"  {r.name}: hypervolume {r.metrics['hypervolume']:.4f}, EU max-over-front "
                      f"{r.metrics['eu_max']:.4f}, {int(r.metrics['front_size'])} front points")
    console.print(f"  planner time: {planner.metrics['seconds_per_placement']:.1f} s per placement at "
                  f"K = {world.scenario.num_devices}")
    console.print(f"wrote {out / 'planner_front.csv'}, {png}")
    return 0


def _cmd_bag(args: argparse.Namespace) -> int:
    from uav_morl.bags.recover import recover

    r = recover(args.source, args.target)
    damage = r["damage"]
    how = (f"{args.source} broke at byte {damage.offset:,} ({damage.cause}); what came before" if damage
           else f"{args.source} was complete; its")
    print(f"{how}: {r['messages']:,} messages on {r['channels']} channel(s) rewritten into {args.target}"
          + (f" ({r['dropped']:,} on undeclared channels dropped)" if r["dropped"] else ""))
    return 0


def _cmd_launch(args: argparse.Namespace) -> int:
    from uav_morl.runtime.dds import check_cyclonedds_uri, domain_id
    from uav_morl.runtime.launcher import launch

    overrides: dict[str, dict] = {"sim_node": {}, "policy_node": {}}
    if args.policy:
        overrides["policy_node"]["policy"] = args.policy if args.policy == "naive" else str(Path(args.policy).resolve())
    if args.preference:
        overrides["policy_node"]["preference"] = list(args.preference)
    for key in ("seed", "missions", "mode", "rate_hz", "pace_hz", "command_timeout"):
        if getattr(args, key) is not None:
            overrides["sim_node"][key] = getattr(args, key)
    from uav_morl.nodes.params import load_node_params
    from uav_morl.runtime.launcher import NODES
    nodes, extra = NODES, []
    if args.record:
        overrides["recorder_node"] = {"path": str(Path(args.record).resolve())}
        extra.append("recorder_node")
    if args.rerun:
        overrides["rerun_node"] = {"save": "" if args.rerun == "spawn" else str(Path(args.rerun).resolve())}
        extra.append("rerun_node")
    if extra:
        peers = load_node_params("sim_node", args.params).wait_for
        overrides["sim_node"]["wait_for"] = list(peers) + extra
        nodes = tuple(extra) + NODES
    domain_id(), check_cyclonedds_uri()           # what each node would fail on, said once, before any starts
    for node in nodes:
        load_node_params(node, args.params, overrides.get(node))
    respawn = {}
    for item in args.respawn:
        node, _, count = item.partition("=")
        if node not in nodes or not count.isdigit():
            raise UsageError(f"--respawn {item!r}: NODE=N with NODE one of {', '.join(nodes)} and N ≥ 0 restarts")
        respawn[node] = int(count)
    return launch(args.params, overrides, nodes=nodes, runtime=args.runtime, respawn=respawn)


def _cmd_preference(args: argparse.Namespace) -> int:
    from uav_morl.runtime.tools import publish_preference

    return publish_preference(args.weights, wait=args.wait)


def _cmd_topics(args: argparse.Namespace) -> int:
    from uav_morl.runtime import tools

    if args.action == "list":
        return tools.list_topics()
    if args.action == "diagram":
        from uav_morl.nodes.diagram import draw
        print(f"wrote {draw(args.out)}")
        return 0
    if not args.name:
        print("uav-morl topics echo NAME: which topic?", file=sys.stderr)
        return 2
    return tools.echo_topic(args.name, count=args.count)


def _threads(text: str) -> int | str:
    """``--threads``: a positive number, or ``auto``."""
    if text == "auto":
        return text
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f"a positive integer or auto, got {text!r}")
    return value


class UsageError(UserError, ValueError):
    """A command-line option out of its range."""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line (what is wrong and what is allowed), exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {' '.join(message.split())} (see {self.prog} --help)\n")


def _count(low: int, high: int = 2 ** 31 - 1):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"an integer in {low:,}..{high:,}, got {text[:40]!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"an integer in {low:,}..{high:,}, got {value:,}")
        return value
    return parse


def _seeds(text: str) -> list[int]:
    """``--seeds``: ``3``, ``0,1,2`` or ``0-2``."""
    try:
        seeds: list[int] = []
        for part in text.split(","):
            low, _, high = part.strip().partition("-")
            first, last = int(low), int(high) if high else int(low)
            if not 0 <= first <= last < 999_998 or last - first >= 10_000:
                raise ValueError
            seeds += range(first, last + 1)
        return seeds
    except ValueError:
        raise argparse.ArgumentTypeError(f"seeds as 3, 0,1,2 or 0-2 (integers in 0..999997), got {text[:40]!r}")


def _trial(text: str) -> tuple[str, int]:
    """``--rerun``: one trial as ``LEARNER:SEED`` (``envelope:1``)."""
    learner, _, seed = text.rpartition(":")
    if not learner or not seed.isdigit() or int(seed) > 999_997:
        raise argparse.ArgumentTypeError(f"a trial as LEARNER:SEED (envelope:1), got {text[:60]!r}")
    return learner, int(seed)


def _number(low: float, high: float = math.inf, open_low: bool = False):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (low < value <= high if open_low else low <= value <= high):
            raise argparse.ArgumentTypeError(f"a finite number {'>' if open_low else '≥'} {low:g}"
                                             + (f" and ≤ {high:g}" if high < math.inf else "") + f", got {text[:40]!r}")
        return value
    return parse


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="uav-morl", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    city = sub.add_parser("city", help="generate the city height map (params/city.npz) and its PNG")
    city.add_argument("--seed", type=int, required=True, help="generator seed")
    city.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    city.add_argument("--out", default=None, help="output .npz (default: the scenario's city_file)")
    city.add_argument("--placement-seed", type=int, default=0, help="placement drawn on the PNG")
    city.set_defaults(func=_cmd_city)

    train = sub.add_parser("train", help="train MOSAC / MOSAC-τ from a config (resumes an interrupted run)")
    train.add_argument("--config", required=True, help="training config, e.g. params/train/mosac_tau.yaml")
    train.add_argument("--out", required=True, help="run folder, e.g. runs/NAME")
    train.add_argument("--total-steps", type=int, default=None, help="override the config's total_steps")
    train.add_argument("--seed", type=int, default=None, help="override the config's seed (a reproduction run)")
    train.add_argument("--threads", type=_threads, default=None,
                       help="override the config's torch threads: a number, or auto (the cores this process may "
                            "use; two runs side by side: 1 each)")
    train.add_argument("--precision", choices=("auto", "float32", "bfloat16"), default=None,
                       help="override the config's precision of the update's matrix products (auto: bf16 only on "
                            "a CPU with bf16 units where it is faster)")
    train.add_argument("--no-resume", action="store_true", help="ignore a trainer_state.pt in --out")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.add_argument("--snapshots", action="store_true",
                       help="keep the policy of every evaluation in OUT/snapshots/ (for uav-morl select); "
                            "training is unchanged")
    train.add_argument("--from-bags", default=None, metavar="DIR",
                       help="train offline from the transitions of the MCAP bags in DIR (no simulator in the loop)")
    train.set_defaults(func=_cmd_train)

    evaluate = sub.add_parser("evaluate", help="the paper's evaluation of a checkpoint, with Naive, and figures")
    evaluate.add_argument("--checkpoint", required=True, help="policy checkpoint (.pt)")
    evaluate.add_argument("--out", default=None, help="output folder (default: beside the checkpoint)")
    evaluate.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    evaluate.add_argument("--placements", type=int, default=20, help="held-out placements per preference")
    evaluate.add_argument("--seed", type=int, default=1_000_000, help="placement of the trajectory figure")
    evaluate.add_argument("--seed-base", type=int, default=1_000_000,
                          help="first evaluation placement seed (training evaluates on 1e6+; use another base "
                               "to report a checkpoint selected by those evaluations)")
    evaluate.add_argument("--planner", action="store_true",
                          help="also the full-knowledge planner's front, and each front's share of its hypervolume")
    evaluate.add_argument("--homing", action="store_true",
                          help="once every buffer is empty, only the moves toward the destination (the policy "
                               "node's homing parameter; not in the paper)")
    evaluate.set_defaults(func=_cmd_evaluate)

    across_ = sub.add_parser("across", help="policies scenario by scenario (K, city, battery) beside Naive and the "
                                            "planner: hypervolume ratio and data share with their spread")
    across_.add_argument("--policy", type=_named_policy, action="append", required=True, metavar="NAME=PATH",
                         help="a policy checkpoint and its label (repeatable)")
    across_.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="the base scenario")
    across_.add_argument("--ks", type=int, nargs="+", default=[3, 5, 6, 9, 10, 12, 16], choices=range(1, 17),
                         metavar="K", help="device counts (1..16)")
    across_.add_argument("--city-seeds", type=int, nargs="*", default=[101, 102, 103], help="unseen cities")
    across_.add_argument("--batteries", type=_number(0.0, 1e6, open_low=True), nargs="*",
                         default=[70.0, 90.0, 110.0, 130.0, 150.0], help="battery capacities b0")
    across_.add_argument("--placements", type=int, default=10, choices=range(1, 1001), metavar="P",
                         help="held-out placements a scenario (1..1000)")
    across_.add_argument("--seed-base", type=int, default=3_000_000, help="first placement seed")
    across_.add_argument("--out", required=True)
    across_.add_argument("--choose", action="store_true",
                         help="also choose one policy by the rule of drivers/across_scenarios.py (on placements kept "
                              "for choosing) and copy it to OUT/policy.pt")
    across_.add_argument("--homing", action="store_true", help="every learnt policy homes once every buffer is "
                                                                "empty (the policy node's homing parameter)")
    across_.set_defaults(func=_cmd_across)

    gaps_ = sub.add_parser("gaps", help="where a policy falls short: its data end beside the planner's, detours "
                                        "home once the buffers are empty, placements whose front misses Naive")
    gaps_.add_argument("--checkpoint", required=True, help="policy checkpoint (.pt)")
    gaps_.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    gaps_.add_argument("--placements", type=int, default=50, choices=range(1, 1001), metavar="P",
                       help="held-out placements (1..1000)")
    gaps_.add_argument("--seed-base", type=int, default=4_000_000, help="first placement seed")
    gaps_.add_argument("--slack", type=_number(0.0), default=5.0, help="battery units beyond the shortest route "
                                                                      "home that count as a detour")
    gaps_.add_argument("--out", required=True, help="the result as JSON")
    gaps_.add_argument("--homing", action="store_true", help="the policy homes once every buffer is empty (the "
                                                             "policy node's homing parameter)")
    gaps_.set_defaults(func=_cmd_gaps)

    select = sub.add_parser("select", help="choose one policy among runs' snapshots on validation placements "
                                           "(battery and Naive constraints, then the data end, then hypervolume)")
    select.add_argument("runs", nargs="+", help="run folders trained with --snapshots")
    select.add_argument("--out", required=True, help="folder for selection.csv, selection.json and policy.pt")
    select.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    select.add_argument("--placements", type=int, default=50, help="validation placements per preference")
    select.add_argument("--seed-base", type=int, default=1_000_000,
                        help="first validation placement seed (keep it apart from the held-out sets reported on)")
    select.add_argument("--data-target", type=float, default=0.95, help="share of the data to collect at w = (1, 0)")
    select.add_argument("--battery-target", type=float, default=34.0, help="battery units at most at w = (0, 1)")
    select.add_argument("--quiet", action="store_true", help="no progress bar")
    select.set_defaults(func=_cmd_select)

    average = sub.add_parser("average", help="one policy from a run's snapshots in a window of steps: the uniform "
                                             "average of their actors' weights")
    average.add_argument("run", help="a run folder trained with --snapshots")
    average.add_argument("--from", dest="first_step", type=int, required=True, help="first step of the window")
    average.add_argument("--to", dest="last_step", type=int, default=None, help="last step (default: the run's last)")
    average.add_argument("--out", required=True, help="the averaged policy checkpoint to write")
    average.set_defaults(func=_cmd_average)

    from uav_morl.learn.onnx_export import SAMPLE_SEED, SAMPLES
    export = sub.add_parser("export", help="a policy checkpoint as an ONNX model for a policy server without torch, "
                                           "checked against the torch policy on mission observations")
    export.add_argument("--onnx", required=True, metavar="POLICY.pt", help="the checkpoint to export to ONNX")
    export.add_argument("--out", required=True, metavar="POLICY.onnx", help="the ONNX model to write")
    export.add_argument("--samples", type=int, default=SAMPLES,
                        help="observations of missions flown by the policy that the export must decide alike on")
    export.add_argument("--seed", type=int, default=SAMPLE_SEED, help="first placement seed of those missions")
    export.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    export.set_defaults(func=_cmd_export)

    demo = sub.add_parser("demo", help="fly missions and write their pictures (the README's main job)")
    demo.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    demo.add_argument("--seed", type=int, default=1_000_000, help="placement seed (held out from training)")
    demo.add_argument("--out", default="runs/demo", help="output folder")
    demo.add_argument("--policy", default=str(SHIPPED_POLICY), help="the MOSAC checkpoint of the four missions")
    demo.add_argument("--generalist", default=str(SHIPPED_GENERALIST),
                      help="the policy of the mission in --other-params ('' leaves that mission out)")
    demo.add_argument("--other-params", default=str(PARAMS_DIR / "scenario_k10.yaml"),
                      help="another scenario of the generalist's family, flown once at w = (1, 0)")
    demo.add_argument("--switch-step", type=int, default=12, help="slot at which the preference switches")
    demo.add_argument("--placements", type=int, default=5, help="held-out placements of the front figure")
    demo.set_defaults(func=_cmd_demo)

    from uav_morl.nodes.params import DEFAULT_MISSION_FILE
    launch = sub.add_parser("launch", help="the node graph as separate processes, on rclpy or over Cyclone DDS "
                                           "(no ROS needed)")
    launch.add_argument("--runtime", choices=("auto", "rclpy", "dds"), default="auto",
                        help="every node's runtime; auto: rclpy when it can be imported, else Cyclone DDS")
    launch.add_argument("--params", default=str(DEFAULT_MISSION_FILE), help="the graph's parameter file")
    launch.add_argument("--policy", default=None, help="a MOSAC checkpoint, or 'naive' (default: the params')")
    launch.add_argument("--preference", type=float, nargs=2, metavar=("W_DATA", "W_ENERGY"), default=None)
    launch.add_argument("--seed", type=int, default=None, help="the first mission's placement seed")
    launch.add_argument("--missions", type=int, default=None, help="missions to fly (0: until Ctrl-C)")
    launch.add_argument("--mode", choices=("lockstep", "realtime"), default=None)
    launch.add_argument("--rate-hz", dest="rate_hz", type=float, default=None, help="real-time slot rate")
    launch.add_argument("--pace-hz", dest="pace_hz", type=float, default=None, help="lockstep: at most N slots/s")
    launch.add_argument("--command-timeout", dest="command_timeout", type=float, default=None)
    launch.add_argument("--record", default=None, metavar="BAG.mcap", help="record every topic to this MCAP file")
    launch.add_argument("--rerun", nargs="?", const="spawn", default=None, metavar="OUT.rrd",
                        help="a live Rerun view: a spawned viewer, or (with a path) an .rrd written as it flies")
    launch.add_argument("--respawn", action="append", default=[], metavar="NODE=N",
                        help="restart NODE up to N times if it dies (repeatable; default policy_node=3, 0: never)")
    launch.set_defaults(func=_cmd_launch)

    collect_ = sub.add_parser("collect", help="fly missions in the batched simulator and write them as MCAP bags")
    collect_.add_argument("--policy", default="random", help="a MOSAC checkpoint, or 'random' (valid actions)")
    collect_.add_argument("--episodes", type=_count(1), required=True, help="missions to write (≥ 1)")
    collect_.add_argument("--out", required=True, help="a folder (collect_<seed>.mcap inside) or a .mcap path")
    collect_.add_argument("--num-envs", dest="num_envs", type=_count(1, 4096), default=16)
    collect_.add_argument("--seed", type=_count(0), default=0, help="placements, preferences and sampling")
    collect_.add_argument("--preference", type=_number(0.0, 1e30), nargs=2, default=None,
                          metavar=("W_DATA", "W_ENERGY"), help="fixed [w_data w_energy], finite, ≥ 0, positive sum "
                          "(default: drawn uniformly on the simplex per mission)")
    collect_.add_argument("--greedy", action="store_true", help="MOSAC: the most likely action, not a sample")
    collect_.add_argument("--temperature", type=_number(0.0, 1e6, open_low=True), default=1.0,
                          help="MOSAC: sample from softmax(l/τ), τ > 0")
    collect_.add_argument("--lean", action="store_true", help="only what training needs (positions, transitions)")
    collect_.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    collect_.set_defaults(func=_cmd_collect)

    from uav_morl.drivers.compare import ALGORITHMS, DEFAULT_ALGORITHMS
    for command, help_text in (
            ("compare", "learners × seeds as Ray Tune trials at one budget (steps, or minutes of training): the "
                        "paper's Fig. 1, Fig. 2 and Table I, with Naive and the planner"),
            ("sweep", "MOSAC config files × seeds as Ray Tune trials, with the same tables and figures")):
        parser_ = sub.add_parser(command, help=help_text)
        if command == "compare":
            parser_.add_argument("--algorithms", nargs="+", default=None, metavar="LEARNER",
                                 help=f"any of {', '.join(ALGORITHMS)} (default: {', '.join(DEFAULT_ALGORITHMS)}; "
                                      f"*-paper: the paper's algorithm alone, no demonstrations), or a config file")
        else:
            parser_.add_argument("--configs", dest="algorithms", nargs="+", required=True, metavar="CONFIG.yaml",
                                 help="MOSAC config files, one learner each (named by the file's stem)")
        parser_.add_argument("--seeds", type=_seeds, nargs="+", default=None,
                             help="seeds: 0 1 2, 0,1,2 or 0-2 (default 0)")
        parser_.add_argument("--steps", type=_count(1), default=None,
                             help="environment steps a trial (MOSAC's schedules are scaled to it; default 20 000)")
        parser_.add_argument("--minutes", type=_number(0, open_low=True), default=None,
                             help="and at most this many minutes of training wall-clock a trial (equal wall-clock)")
        parser_.add_argument("--eval-every", dest="eval_every", type=_count(1), default=None,
                             help="steps between evaluations (default: only at the end)")
        parser_.add_argument("--eval-minutes", dest="eval_minutes", type=_number(0, open_low=True), default=None,
                             help="minutes of training between evaluations (instead of --eval-every)")
        parser_.add_argument("--placements", type=_count(1, 1000), default=None,
                             help="held-out placements an evaluation (default 5)")
        parser_.add_argument("--no-planner", dest="no_planner", action="store_true", help="skip the planner's front")
        parser_.add_argument("--threads", type=_count(1, 256), default=None,
                             help="torch threads (and CPUs) a trial (default 1)")
        parser_.add_argument("--concurrency", type=_count(1, 4096), default=None,
                             help="trials at once (default: CPUs ÷ threads)")
        parser_.add_argument("--address", default=None,
                             help="a running Ray cluster, host:port or ray://host:port (default: Ray on this "
                                  "machine); --out must then be storage every node sees")
        parser_.add_argument("--restore", action="store_true",
                             help="continue the interrupted comparison in --out where it stopped (the options not "
                                  "given are its own)")
        parser_.add_argument("--rerun", type=_trial, nargs="+", default=None, metavar="LEARNER:SEED",
                             help="run these finished trials of the comparison in --out again from scratch (a "
                                  "trial whose wall-clock was shared): the reruns stand for them in the tables")
        parser_.add_argument("--report", action="store_true",
                             help="run nothing: the tables and figures of the comparison in --out as it stands")
        parser_.add_argument("--out", default=f"runs/{command}")
        parser_.add_argument("--quiet", action="store_true", help="no progress table")
        parser_.add_argument("--params", default=None, help="scenario parameter file")
        parser_.set_defaults(func=_cmd_compare)

    planner = sub.add_parser("planner", help="the full-knowledge planner's front on held-out placements")
    planner.add_argument("--placements", type=int, default=5)
    planner.add_argument("--seed-base", dest="seed_base", type=int, default=1_000_000)
    planner.add_argument("--out", default="runs/planner")
    planner.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    planner.set_defaults(func=_cmd_planner)

    replay_ = sub.add_parser("replay", help="a bag as a Rerun recording (.rrd), or live in a Rerun viewer")
    replay_.add_argument("bag", help="an MCAP bag (from launch --record, collect or ros2 bag record)")
    replay_.add_argument("--save", default=None, metavar="OUT.rrd", help="write a recording (default: BAG.rrd)")
    replay_.add_argument("--spawn", action="store_true", help="stream to a spawned Rerun viewer instead")
    replay_.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    replay_.set_defaults(func=_cmd_replay)

    bag = sub.add_parser("bag", help="repair bags")
    bag_sub = bag.add_subparsers(dest="bag_command", required=True)
    recover_ = bag_sub.add_parser("recover", help="rewrite a bag a killed recorder left (no summary, a last chunk "
                                                  "cut short) into a complete MCAP file every reader takes")
    recover_.add_argument("source", metavar="IN", help="the damaged bag")
    recover_.add_argument("target", metavar="OUT", help="the complete bag to write (not IN)")
    recover_.set_defaults(func=_cmd_bag)

    preference = sub.add_parser("preference", help="publish a preference [w_data, w_energy] on /preference")
    preference.add_argument("weights", type=float, nargs="+", metavar="W", help="w_data w_energy")
    preference.add_argument("--wait", type=float, default=5.0, help="seconds to wait for the policy node")
    preference.set_defaults(func=_cmd_preference)

    topics = sub.add_parser("topics", help="list the graph's topics or echo one (over DDS, like ros2 topic)")
    topics.add_argument("action", choices=("list", "echo", "diagram"))
    topics.add_argument("name", nargs="?", default=None, help="topic to echo, e.g. /uav/pose")
    topics.add_argument("--count", type=int, default=0, help="messages to print (0: until Ctrl-C)")
    topics.add_argument("--out", default="docs/node_graph.png", help="diagram: the PNG to write")
    topics.set_defaults(func=_cmd_topics)
    return parser


def main(argv: list[str] | None = None) -> int:
    # OpenMP's idle threads sleep instead of spinning, unless the environment says otherwise; read once, when torch
    # loads its OpenMP runtime, so before the parser's imports load torch (uav_morl.learn.arithmetic says why)
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as done:                  # --help (0), or a bad option, said on one line (2)
        return done.code if isinstance(done.code, int) else 2
    try:
        return args.func(args)
    except (UserError, FileNotFoundError) as err:
        text = " ".join(str(err).split()) or type(err).__name__
        print(f"uav-morl {args.command}: {text}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:                   # Ctrl-C: what was written stays (a run resumes from its checkpoint)
        way_on = {"train": "; the same command continues from its last checkpoint",
                  "compare": "; --restore continues it", "sweep": "; --restore continues it"}
        print(f"\nuav-morl {args.command}: interrupted{way_on.get(args.command, '')}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
