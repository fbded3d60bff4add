"""``uav-morl compare`` and ``uav-morl sweep``: learners × seeds as Ray Tune trials, the paper's Fig. 1, Fig. 2 and
Table I built from the trials' results.

Every trial (:mod:`uav_morl.drivers.trials`) gets the same budget: ``steps`` environment steps, and with
``seconds`` at most that many seconds of training wall-clock (evaluations left out), which makes it a comparison at
equal wall-clock on the machine it runs on. Each is evaluated by the same code (DESIGN §4: W_test, the same held-out
placements, greedy policies) every ``eval_every`` steps or every ``eval_seconds`` of training:

* **MOSAC** at H0 ∈ {0.1, 0.3, 0.5, 0.7}·H_max and **MOSAC-τ** — the configs of ``params/train/`` (or, for a sweep,
  any config files), their schedules scaled to the step budget (:func:`~uav_morl.drivers.trials.budget_config`).
  ``mosac-tau`` … is the demonstrated variant (``mosac_tau.yaml``, the shipped config), ``mosac-tau-paper`` … the
  paper's algorithm alone (``*_paper.yaml``); each is labelled by its config's ``name``;
* **Envelope** and **GPI-LS** — morl-baselines 1.3.0 at its defaults (:mod:`uav_morl.references.baselines`);
* the references **Naive** (N = 0..K) and the full-knowledge **Planner**, on the same placements.

The trials run on Ray Tune (:mod:`uav_morl.drivers.tuning`): on this machine by default, on a cluster with
``address``; ``restore`` continues an interrupted comparison in ``out`` (``comparison.json`` must match what is
asked, or the restore is refused naming what differs). ``rerun`` runs finished trials again from scratch, each
(learner, seed) given, in an experiment of its own under ``out/reruns/<n>/`` — for a trial whose wall-clock budget
was spent on a machine that something else was loading: the rerun stands for the trial in the tables and figures,
and the run it replaces stays on disk, named under the table. The output folder holds ``curves.csv`` (every
evaluation of every trial), ``fig1_learning_curves.png`` (HV, EUM and Sparsity against steps and against training minutes, mean ±
std over seeds, Naive and the Planner as lines), ``fig2_fronts.png`` (the final fronts averaged over seeds, beside
the references), ``table.csv`` / ``table.md`` (Table I: throughput, final HV ± std over seeds and the training time
to reach HV 0.3, 0.45 and 0.5), ``fronts.csv``, ``summary.json``, ``runs/`` (each trial's own metrics) and
``trials/`` (the Tune experiment, with its checkpoints).
"""

import csv
import dataclasses
import json
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from uav_morl import UserError
from uav_morl.drivers.trials import BASELINES, TrialSpec, front_from_record
from uav_morl.evaluation.fronts import FrontReport, indicators
from uav_morl.evaluation.metrics import preference_grid
from uav_morl.evaluation.report import write_front_csv
from uav_morl.learn.config import TrainConfig
from uav_morl.references.baselines import LABELS as BASELINE_LABELS
from uav_morl.references.naive import evaluate_naive

DEMONSTRATED = {"mosac-h01": "mosac_h01.yaml", "mosac-h03": "mosac_h03.yaml", "mosac-h05": "mosac_h05.yaml",
                "mosac-h07": "mosac_h07.yaml", "mosac-tau": "mosac_tau.yaml"}
MOSAC_CONFIGS = {**DEMONSTRATED, **{f"{key}-paper": file.replace(".yaml", "_paper.yaml")
                                    for key, file in DEMONSTRATED.items()}}
ALGORITHMS = tuple(MOSAC_CONFIGS) + BASELINES
DEFAULT_ALGORITHMS = ("mosac-tau-paper", "mosac-tau") + BASELINES
THRESHOLDS = (0.3, 0.45, 0.5)
SPEC_FILE = "comparison.json"


class ComparisonMismatch(UserError, ValueError):
    """A restore asked of a folder that holds another comparison."""


def config_files(algorithms: list[str], params_dir: str | Path) -> dict[str, str | None]:
    """Each learner's MOSAC config file (``None`` for a baseline); a learner may also be a config file itself."""
    unknown = [a for a in algorithms if a not in ALGORITHMS and not a.endswith((".yaml", ".yml"))]
    if unknown:
        raise UserError(f"unknown learner {unknown[0][:60]!r}; choose from {', '.join(ALGORITHMS)}, or name a MOSAC "
                        f"config file (*.yaml)")
    files: dict[str, str | None] = {}
    for name in algorithms:
        if name in BASELINES:
            files[name] = None
        else:
            path = Path(params_dir) / "train" / MOSAC_CONFIGS[name] if name in MOSAC_CONFIGS else Path(name)
            TrainConfig.load(path)                       # a config that does not load is refused before any trial
            files[learner_key(name)] = str(path.resolve())
    return files


def learner_key(name: str) -> str:
    """A learner's name in tables and folders: its own, or a config file's stem."""
    return Path(name).stem.replace("_", "-") if name.endswith((".yaml", ".yml")) else name


def labels(files: dict[str, str | None]) -> dict[str, str]:
    """The label of each learner in the tables and figures: a MOSAC config's ``name``, a baseline's own."""
    return {key: TrainConfig.load(path).name if path else BASELINE_LABELS[key] for key, path in files.items()}


def _check_budget(steps: int, seeds: list[int], eval_every: int | None, placements: int, seconds: float | None,
                  eval_seconds: float | None) -> None:
    for key, value in (("steps", steps), ("placements", placements)) + ((("eval_every", eval_every),)
                                                                        if eval_every is not None else ()):
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise UserError(f"compare: {key} must be a positive integer, got {value!r}")
    for key, value in (("seconds", seconds), ("eval_seconds", eval_seconds)):
        if value is not None and not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise UserError(f"compare: {key} must be a positive number of seconds, got {value!r}")
    if not seeds:
        raise UserError("compare: at least one seed is needed")
    bad = [s for s in seeds if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 999_998]
    if bad:
        raise UserError(f"compare: a seed is an integer in 0..999997, got {bad[0]!r}")


def _check_restore(out: Path, asked: dict[str, Any]) -> None:
    path = out / SPEC_FILE
    if not path.exists():
        raise ComparisonMismatch(f"{out}: no {SPEC_FILE} there, so no comparison to restore")
    saved = json.loads(path.read_text())
    differs = [key for key in sorted(set(saved) | set(asked)) if saved.get(key) != asked.get(key)]
    if differs:
        key = differs[0]
        raise ComparisonMismatch(f"{out} holds another comparison: {key} is {str(saved.get(key))[:80]} there, "
                                 f"{str(asked.get(key))[:80]} asked" + (f" (and {len(differs) - 1} more)"
                                                                        if len(differs) > 1 else ""))


def compare(world, algorithms: list[str], steps: int, seeds: list[int], eval_every: int | None, placements: int,
            out: str | Path, params_dir: str | Path, planner: bool = True, log: Callable = print,
            show_progress: bool = True, seconds: float | None = None, eval_seconds: float | None = None,
            threads: int = 1, address: str | None = None, concurrency: int | None = None, restore: bool = False,
            scenario_file: str | Path | None = None, report_only: bool = False,
            rerun: list[tuple[str, int]] | None = None) -> dict:
    """Run the comparison (or continue it, with ``restore``; run some of its finished trials again, with
    ``rerun``: (learner, seed) pairs) and write its tables and figures from its finished trials; returns the summary
    (also ``summary.json``). ``report_only``: run nothing, write the tables and figures of the comparison in ``out``
    as it stands (its unfinished trials listed with their progress)."""
    from uav_morl.drivers.tuning import RERUNS, experiments, read_comparison, read_trials, run_trials
    from uav_morl.scenario import DEFAULT_SCENARIO_FILE

    _check_budget(steps, seeds, eval_every, placements, seconds, eval_seconds)
    if eval_every is None and eval_seconds is None:
        eval_every = steps
    files = config_files(algorithms, params_dir)
    label = labels(files)
    out = Path(out).resolve()
    scenario_file = str(Path(scenario_file or DEFAULT_SCENARIO_FILE).resolve())
    asked = {"learners": files, "seeds": seeds, "steps": steps, "seconds": seconds, "eval_every": eval_every,
             "eval_seconds": eval_seconds, "placements": placements, "threads": threads, "scenario": scenario_file}
    if address is not None:
        from uav_morl.drivers.tuning import probe
        probe(address)                               # a cluster that does not answer: nothing is started or written
    reruns = list(dict.fromkeys(rerun or []))
    if reruns and report_only:
        raise UserError("--rerun runs trials and --report runs none: give one of them")
    if restore or report_only or reruns:
        _check_restore(out, asked)
        if reruns:
            _check_reruns(reruns, read_comparison(out)[0], out)
    elif (out / "trials").exists():
        raise UserError(f"{out} already holds a comparison: continue it with --restore, or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    if not report_only:
        (out / SPEC_FILE).write_text(json.dumps(asked, indent=2))
    specs = [TrialSpec(learner=key, seed=seed, steps=steps, placements=placements, scenario_file=scenario_file,
                       runs_dir=str(out / "runs"), config_file=path, eval_every=eval_every, seconds=seconds,
                       eval_seconds=eval_seconds, threads=threads)
             for seed in seeds for key, path in files.items()]      # seed-major: every learner's first seed first
    started = time.perf_counter()
    verbose = 1 if show_progress else 0
    if restore:                                      # every experiment of the comparison with trials left to run
        for folder in experiments(out):
            held = read_trials(folder)
            if not held or any(r.state != "finished" for r in held):
                run_trials(specs, folder, address=address, concurrency=concurrency, restore=True, log=log,
                           verbose=verbose)
    elif not report_only and not reruns:
        run_trials(specs, out, address=address, concurrency=concurrency, log=log, verbose=verbose)
    if reruns:
        folder = out / RERUNS / str(len(experiments(out)))
        again = [dataclasses.replace(spec, runs_dir=str(folder / "runs")) for spec in specs
                 if (spec.learner, spec.seed) in reruns]
        log(f"running again in {folder}: {', '.join(spec.name for spec in again)}")
        run_trials(again, folder, address=address, concurrency=concurrency, log=log, verbose=verbose)
    records, replaced = read_comparison(out)
    failures = {r.spec.name: r.error for r in records if r.state == "failed"}
    unfinished = {r.spec.name: r.rows[-1] if r.rows else None for r in records if r.state == "unfinished"}
    for name, error in failures.items():
        log(f"compare: trial {name} failed: {error}")
    curves = [{"algorithm": r.spec.learner, "seed": r.spec.seed, **{k: v for k, v in row.items() if k != "front"}}
              for r in records if r.state == "finished" for row in r.rows]
    _write_curves(out / "curves.csv", curves)
    fronts: dict[str, list[FrontReport]] = {}
    for r in records:
        if r.state == "finished":
            fronts.setdefault(r.spec.learner, []).append(front_from_record(r.rows[-1]["front"]))
    references = [evaluate_naive(world, placements=placements)]
    if planner:
        from uav_morl.references.planner import evaluate_planner
        references.append(evaluate_planner(world, placements=placements))
    averaged = {key: average_front(reports, label[key]) for key, reports in fronts.items()}
    table = summary_table(curves, averaged, references)
    wall = time.perf_counter() - started
    budget = f"{steps:,} steps" + (f" or {seconds / 60:g} min of training" if seconds else "")
    _write_table(out, table, budget, seeds, placements, wall, failures, unfinished, replaced)
    _write_fronts(out / "fronts.csv", list(averaged.values()) + references)
    from uav_morl.evaluation.figures import comparison_curves_figure, comparison_fronts_figure
    if curves:
        comparison_curves_figure(out / "fig1_learning_curves.png", curves, label,
                                 title=f"{budget} a trial, seeds {', '.join(map(str, seeds))}, {placements} placements",
                                 references={r.name: r.metrics["hypervolume"] for r in references})
    comparison_fronts_figure(out / "fig2_fronts.png", list(averaged.values()), references,
                             title=f"final greedy fronts (mean over seeds), {placements} placements")
    summary = {**asked, "wall_s": round(wall, 1), "failures": failures, "unfinished": sorted(unfinished),
               "replaced": [record.spec.name for record in replaced], "table": table}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _check_reruns(reruns: list[tuple[str, int]], records, out: Path) -> None:
    """Each trial to run again is one of the comparison's, and finished (an unfinished one is continued instead,
    by ``restore``)."""
    states = {(r.spec.learner, r.spec.seed): r.state for r in records}
    for learner, seed in reruns:
        if (learner, seed) not in states:
            raise UserError(f"--rerun {learner[:60]}:{seed}: no such trial in {out}; its trials are "
                            + ", ".join(f"{key}:{s}" for key, s in sorted(states))[:300])
        if states[learner, seed] != "finished":
            raise UserError(f"--rerun {learner}:{seed}: that trial is {states[learner, seed]}, not finished; "
                            f"continue it with --restore first")


def average_front(reports: list[FrontReport], name: str) -> FrontReport:
    """The mean over seeds of each preference's return (the paper's "average Pareto front")."""
    first = reports[0]
    returns = np.mean([r.returns for r in reports], axis=0)
    data = np.mean([r.data for r in reports], axis=0)
    battery = np.mean([r.battery for r in reports], axis=0)
    arrived = np.mean([r.arrived for r in reports], axis=0)
    weights = first.weights if first.weights is not None else preference_grid()
    return FrontReport(name, weights, returns, data, battery, arrived, indicators(returns, weights))


def summary_table(curves: list[dict], averaged: dict[str, FrontReport], references: list[FrontReport]) -> list[dict]:
    """Table I: per learner, over its seeds, the final step, training seconds and throughput, the final greedy HV,
    EUM and Sparsity, the HV of the mean front against the Planner's, and the training seconds to first reach each
    of :data:`THRESHOLDS` (the mean over the seeds that reach it, and how many do)."""
    planner = next((r for r in references if r.name == "Planner"), None)
    rows = []
    for key, front in averaged.items():
        seeds = sorted({r["seed"] for r in curves if r["algorithm"] == key})
        runs = [sorted((r for r in curves if r["algorithm"] == key and r["seed"] == s), key=lambda r: r["step"])
                for s in seeds]
        finals = [run[-1] for run in runs]
        train_s = np.array([r["train_s"] for r in finals], float)
        steps = np.array([r["step"] for r in finals], float)
        updates = np.array([r["updates"] if r.get("updates") is not None else np.nan for r in finals], float)
        hv = np.array([r["greedy_hypervolume"] for r in finals], float)
        row = {"algorithm": front.name, "key": key, "seeds": len(finals),
               "steps_mean": float(steps.mean()), "train_s_mean": float(train_s.mean()),
               "train_s_std": float(train_s.std()),
               "steps_per_s": float(np.mean(steps / np.maximum(train_s, 1e-9))),
               "updates_per_s": float(np.mean(updates / np.maximum(train_s, 1e-9))),
               "hv_mean": float(hv.mean()), "hv_std": float(hv.std()),
               "eum_mean": float(np.mean([r["greedy_eum"] for r in finals])),
               "sparsity_mean": float(np.mean([r["greedy_sparsity"] for r in finals])),
               "front_hv": front.metrics["hypervolume"],
               "planner_gap": (front.metrics["hypervolume"] / planner.metrics["hypervolume"]
                               if planner is not None else float("nan"))}
        for threshold in THRESHOLDS:
            reached = [next((r["train_s"] for r in run if r["greedy_hypervolume"] >= threshold), None) for run in runs]
            times = [t for t in reached if t is not None]
            row[f"time_to_{threshold:g}_s"] = float(np.mean(times)) if times else float("nan")
            row[f"reached_{threshold:g}"] = len(times)
        rows.append(row)
    for ref in references:
        rows.append({"algorithm": ref.name, "key": ref.name.lower(), "seeds": 0, "front_hv": ref.metrics["hypervolume"],
                     "hv_mean": ref.metrics["hypervolume"], "sparsity_mean": ref.metrics.get("sparsity", float("nan")),
                     "planner_gap": (ref.metrics["hypervolume"] / planner.metrics["hypervolume"]
                                     if planner is not None else float("nan"))})
    return rows


COLUMNS = ["algorithm", "seeds", "steps_mean", "train_s_mean", "train_s_std", "steps_per_s", "updates_per_s",
           "hv_mean", "hv_std", "eum_mean", "sparsity_mean", "front_hv", "planner_gap"] + \
    [f"{kind}_{t:g}{unit}" for t in THRESHOLDS for kind, unit in (("time_to", "_s"), ("reached", ""))]


def _write_table(out: Path, table: list[dict], budget: str, seeds: list[int], placements: int, wall: float,
                 failures: dict[str, str], unfinished: dict[str, dict | None], replaced=()) -> None:
    with open(out / "table.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(table)
    fmt = lambda v, f: "–" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, f)  # noqa
    lines = [f"Budget {budget} a trial, seeds {seeds}, greedy policies evaluated on {placements} held-out "
             f"placements × 101 preferences; {wall / 60:.1f} min for this call.", "",
             "| learner | seeds | steps | training s | env-steps/s | updates/s | HV (mean ± std over seeds) | EUM | "
             "HV of the mean front | HV / HV_planner | "
             + " | ".join(f"time to HV {t:g} (s, seeds)" for t in THRESHOLDS)
             + " |", "|---" * (10 + len(THRESHOLDS)) + "|"]
    for r in table:
        if r.get("seeds"):
            reach = " | ".join(f"{fmt(r[f'time_to_{t:g}_s'], '.0f')} ({r[f'reached_{t:g}']}/{r['seeds']})"
                               for t in THRESHOLDS)
            lines.append(f"| {r['algorithm']} | {r['seeds']} | {fmt(r['steps_mean'], ',.0f')} | "
                         f"{fmt(r['train_s_mean'], '.0f')} ± {fmt(r['train_s_std'], '.0f')} | "
                         f"{fmt(r['steps_per_s'], '.1f')} | {fmt(r['updates_per_s'], '.1f')} | "
                         f"{fmt(r['hv_mean'], '.3f')} ± {fmt(r['hv_std'], '.3f')} | {fmt(r['eum_mean'], '.3f')} | "
                         f"{fmt(r['front_hv'], '.3f')} | {fmt(r['planner_gap'], '.2f')} | {reach} |")
        else:
            lines.append(f"| {r['algorithm']} (reference) | – | – | – | – | – | – | – | {fmt(r['front_hv'], '.3f')} | "
                         f"{fmt(r['planner_gap'], '.2f')} | " + " | ".join("–" for _ in THRESHOLDS) + " |")
    if failures:
        lines += ["", "Failed trials: " + "; ".join(f"{name}: {error}" for name, error in failures.items())]
    if unfinished:
        lines += ["", "Not finished (not in the table): " + "; ".join(
            f"{name} at step {row['step']:,}, {row['train_s']:.0f} s, HV {row['greedy_hypervolume']:.3f}"
            if row else f"{name} not evaluated yet" for name, row in unfinished.items())]
    if replaced:
        lines += ["", "Run again (the earlier run is not in the table): " + "; ".join(
            f"{r.spec.name}, first run at step {r.rows[-1]['step']:,}, {r.rows[-1]['train_s']:.0f} s, "
            f"HV {r.rows[-1]['greedy_hypervolume']:.3f}" if r.rows else f"{r.spec.name}, first run not evaluated"
            for r in replaced)]
    (out / "table.md").write_text("\n".join(lines) + "\n")


def _write_curves(path: Path, curves: list[dict]) -> None:
    keys = ["algorithm", "seed", "step", "train_s", "updates", "greedy_hypervolume", "greedy_eum", "greedy_eu_max",
            "greedy_sparsity"]
    curves = sorted(curves, key=lambda r: (r["algorithm"], r["seed"], r["step"]))
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(curves)


def _write_fronts(path: Path, reports: list[FrontReport]) -> None:
    write_front_csv(path, reports)
