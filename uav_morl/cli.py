"""``uav-morl``: the project's command line."""

import argparse
import sys
import time
from pathlib import Path

from uav_morl.scenario import DEFAULT_SCENARIO_FILE


def _cmd_city(args: argparse.Namespace) -> int:
    from uav_morl.scenario import Scenario
    from uav_morl.sim.city import City
    from uav_morl.sim.env import HarvestEnv
    from uav_morl.sim.render import save_map
    from uav_morl.sim.world import World

    scenario = Scenario.load(args.params)
    city = City.generate(args.seed, (scenario.area_x, scenario.area_y))
    out = Path(args.out) if args.out else scenario.city_path
    out.parent.mkdir(parents=True, exist_ok=True)
    city.save(out)
    world = World.build(scenario.replace(city_file=str(out.resolve())), city)
    env = HarvestEnv(world=world)
    env.reset(seed=args.placement_seed)
    png = save_map(out.with_suffix(".png"), world, env.device_positions(),
                   title=f"city seed {args.seed}: {len(city.buildings())} buildings, "
                         f"{city.free_mask.mean():.0%} free; devices of placement seed {args.placement_seed}")
    print(f"wrote {out} ({city.shape[0]}x{city.shape[1]} cells of 5 m, heights "
          f"{city.heights[city.heights > 0].min():.0f}-{city.heights.max():.0f} m) and {png}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from uav_morl.references.naive import NaivePolicy
    from uav_morl.rollout import fly
    from uav_morl.sim.env import HarvestEnv
    from uav_morl.sim.render import save_map

    console = Console()
    start = time.perf_counter()
    env = HarvestEnv(args.params)
    s = env.scenario
    table = Table(title=f"Naive missions on placement seed {args.seed} (K = {s.num_devices}, b0 = "
                        f"{s.battery_capacity:g})")
    for column in ("policy", "data collected", "of total", "battery used", "steps", "arrived"):
        table.add_column(column, justify="right")
    paths, labels = [], []
    for n in range(s.num_devices + 1):
        policy = NaivePolicy.for_scenario(s, n)
        episode = fly(env, policy.act, seed=args.seed, reset=policy.reset)
        table.add_row(f"Naive N={n}", f"{episode.data:,.0f}", f"{episode.data / s.total_data:.1%}",
                      f"{episode.battery_used:g}", str(episode.length), "yes" if episode.arrived else "NO")
        if n in (0, s.num_devices // 2, s.num_devices):
            paths.append(episode.path)
            labels.append(f"Naive N={n}: {episode.data / s.total_data:.0%} data, {episode.battery_used:g} battery")
    console.print(table)
    out = Path(args.out)
    png = save_map(out / "naive_trajectories.png", env.world, episode.devices, paths, labels,
                   title=f"Naive trajectories, placement seed {args.seed}")
    console.print(f"wrote {png}  ({time.perf_counter() - start:.1f} s)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uav-morl", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    city = sub.add_parser("city", help="generate the city height map (params/city.npz) and its PNG")
    city.add_argument("--seed", type=int, required=True, help="generator seed")
    city.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    city.add_argument("--out", default=None, help="output .npz (default: the scenario's city_file)")
    city.add_argument("--placement-seed", type=int, default=0, help="placement drawn on the PNG")
    city.set_defaults(func=_cmd_city)

    demo = sub.add_parser("demo", help="fly missions and write their pictures (the README's main job)")
    demo.add_argument("--params", default=str(DEFAULT_SCENARIO_FILE), help="scenario parameter file")
    demo.add_argument("--seed", type=int, default=1_000_000, help="placement seed (held out from training)")
    demo.add_argument("--out", default="runs/demo", help="output folder")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
