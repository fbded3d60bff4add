"""``uav-morl compare``: the paper's comparison (Fig. 1, Fig. 2, Table I) on this project's environment, in one run.

Every algorithm is trained for the same number of environment steps, for each seed, one after the other on this
machine, and evaluated by the same code (DESIGN §4: W_test, the same held-out placements, greedy policies):

* **MOSAC** at H0 ∈ {0.1, 0.3, 0.5, 0.7}·H_max and **MOSAC-τ** — the configs of ``params/train/``, with the step
  budget, the evaluation cadence and the seed of this run; at a budget below the paper's 500K their schedules
  (warm-up, τ decay μ_τ, target-entropy decay) are scaled by budget / 500K, as the paper's are set for 500K. By
  default the demonstrated variants (``mosac-tau`` … ``mosac_tau.yaml``, the shipped config); the paper's algorithm
  alone is ``mosac-tau-paper``, ``mosac-h01-paper`` … (``*_paper.yaml``). Each is labelled by its config's ``name``
  ("MOSAC-τ (demonstrated)", "MOSAC-τ", …) in the tables and figures;
* **Envelope** and **GPI-LS** — morl-baselines 1.3.0 at its defaults (:mod:`uav_morl.references.baselines`);
* the references **Naive** (N = 0..K) and the full-knowledge **Planner**, on the same placements.

The output folder holds ``curves.csv`` (every evaluation of every run), ``fig1_learning_curves.png`` (HV, EUM and
Sparsity against steps, mean ± std over seeds), ``fig2_fronts.png`` (the final fronts, averaged over seeds, beside
Naive and the Planner), ``table.csv`` / ``table.md`` (Table I: training wall-clock for the same steps, measured
here, throughput against MOSAC-τ's, final HV / EUM / Sparsity and the planner gap HV / HV_planner), ``fronts.csv``
and, per run, the algorithm's own folder (metrics, checkpoints).
"""

import csv
import dataclasses
import json
import time
from pathlib import Path
from typing import Callable

import numpy as np

from uav_morl.learn.config import TrainConfig
from uav_morl.evaluation.fronts import FrontReport, indicators
from uav_morl.references.naive import evaluate_naive
from uav_morl.evaluation.report import write_front_csv
from uav_morl.evaluation.metrics import preference_grid

DEMONSTRATED = {"mosac-h01": "mosac_h01.yaml", "mosac-h03": "mosac_h03.yaml", "mosac-h05": "mosac_h05.yaml",
                "mosac-h07": "mosac_h07.yaml", "mosac-tau": "mosac_tau.yaml"}
MOSAC_CONFIGS = {**DEMONSTRATED, **{f"{key}-paper": file.replace(".yaml", "_paper.yaml")
                                    for key, file in DEMONSTRATED.items()}}
BASELINES = ("envelope", "gpi-ls")
ALGORITHMS = tuple(MOSAC_CONFIGS) + BASELINES
DEFAULT_ALGORITHMS = tuple(DEMONSTRATED) + BASELINES
BASELINE_LABELS = {"envelope": "Envelope", "gpi-ls": "GPI-LS"}
PAPER_STEPS = 500_000


def labels(algorithms, params_dir: str | Path) -> dict[str, str]:
    """The label of each algorithm in the tables and figures: a MOSAC config's ``name``, a baseline's own."""
    return {name: (TrainConfig.load(Path(params_dir) / "train" / MOSAC_CONFIGS[name]).name
                   if name in MOSAC_CONFIGS else BASELINE_LABELS[name]) for name in algorithms}


def budget_config(config: TrainConfig, steps: int, seed: int, eval_every: int, placements: int) -> TrainConfig:
    """A shipped config run at another budget: schedules scaled by steps / 500K, evaluation as asked."""
    scale = min(1.0, steps / PAPER_STEPS)
    scaled = lambda n: max(1, int(round(n * scale)))                      # noqa: E731
    return dataclasses.replace(
        config, total_steps=steps, seed=seed, eval_every=eval_every, eval_placements=placements,
        checkpoint_every=steps, warmup_steps=min(scaled(config.warmup_steps), steps // 2),
        buffer_size=min(config.buffer_size, max(steps, 1)),
        entropy_decay_steps=scaled(config.entropy_decay_steps),
        temperature_decay_steps=scaled(config.temperature_decay_steps))


def train_mosac(name: str, world, steps: int, seed: int, eval_every: int, placements: int, out: Path,
                params_dir: Path, show_progress: bool = True) -> tuple[list[dict], FrontReport]:
    """Train the config of ``name`` at this budget; its final greedy front is labelled by the config's ``name``."""
    import torch

    from uav_morl.drivers.training import trainer_for
    config = budget_config(TrainConfig.load(params_dir / "train" / MOSAC_CONFIGS[name]), steps, seed, eval_every,
                           placements)
    # every run of the comparison computes on the comparison's threads (uav-morl compare --threads); its config says so
    config = dataclasses.replace(config, threads=torch.get_num_threads())
    trainer = trainer_for(config, world.scenario, out, resume=False, world=world)
    trainer.run(show_progress=show_progress)
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    # the trainer always evaluates at total_steps: its last greedy front is the run's final one
    front = dataclasses.replace(trainer.last_reports["greedy"], name=config.name)
    return [{"step": r["step"], "train_s": r["train_s"], "updates": r["updates"],
             **{k: r[k] for k in r if k.startswith("greedy_")}} for r in rows], front


def train_baseline_run(name: str, world, steps: int, seed: int, eval_every: int, placements: int, out: Path,
                       log: Callable = print, show_progress: bool = True) -> tuple[list[dict], FrontReport]:
    from uav_morl.references.baselines import train_baseline
    final: list[FrontReport] = []
    rows = train_baseline(name, world, steps, seed, eval_every, placements, out, log=log,
                          show_progress=show_progress, on_final=final.append)
    return [{"step": r["step"], "train_s": r["wall_s"], "updates": r.get("updates"),
             **{k: r[k] for k in r if k.startswith("greedy_")}} for r in rows], final[0]


def compare(world, algorithms: list[str], steps: int, seeds: list[int], eval_every: int, placements: int,
            out: str | Path, params_dir: str | Path, planner: bool = True, log: Callable = print,
            show_progress: bool = True) -> dict:
    unknown = [a for a in algorithms if a not in ALGORITHMS]
    if unknown:
        raise ValueError(f"compare: unknown algorithm {unknown[0]!r}; choose from {', '.join(ALGORITHMS)}")
    for key, value in (("steps", steps), ("eval_every", eval_every), ("placements", placements)):
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise ValueError(f"compare: {key} must be a positive integer, got {value!r}")
    if not seeds:
        raise ValueError("compare: at least one seed is needed")
    out, params_dir = Path(out), Path(params_dir)
    label = labels(algorithms, params_dir)
    out.mkdir(parents=True, exist_ok=True)
    curves: list[dict] = []
    fronts: dict[str, list[FrontReport]] = {}
    started = time.perf_counter()
    for name in algorithms:
        for seed in seeds:
            run_dir = out / name / f"seed{seed}"
            log(f"compare: {label[name]}, seed {seed}, {steps:,} steps → {run_dir}")
            if name in MOSAC_CONFIGS:
                rows, front = train_mosac(name, world, steps, seed, eval_every, placements, run_dir, params_dir,
                                          show_progress)
            else:
                rows, front = train_baseline_run(name, world, steps, seed, eval_every, placements, run_dir, log,
                                                 show_progress)
            curves += [{"algorithm": name, "seed": seed, **r} for r in rows]
            fronts.setdefault(name, []).append(front)
            _write_curves(out / "curves.csv", curves)              # as it goes: a long run shows its progress
    references = [evaluate_naive(world, placements=placements)]
    if planner:
        from uav_morl.references.planner import evaluate_planner
        references.append(evaluate_planner(world, placements=placements))
    averaged = {name: average_front(reports, label[name]) for name, reports in fronts.items()}
    table = summary_table(curves, averaged, references, steps)
    _write_table(out, table, steps, seeds, placements, time.perf_counter() - started)
    _write_fronts(out / "fronts.csv", list(averaged.values()) + references)
    from uav_morl.evaluation.figures import comparison_curves_figure, comparison_fronts_figure
    comparison_curves_figure(out / "fig1_learning_curves.png", curves, label,
                             title=f"{steps:,} steps, seeds {', '.join(map(str, seeds))}, {placements} placements")
    comparison_fronts_figure(out / "fig2_fronts.png", list(averaged.values()), references,
                             title=f"final greedy fronts (mean over {len(seeds)} seed(s)), {placements} placements")
    summary = {"steps": steps, "seeds": seeds, "placements": placements, "algorithms": algorithms,
               "wall_s": round(time.perf_counter() - started, 1), "table": table}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def average_front(reports: list[FrontReport], name: str) -> FrontReport:
    """The mean over seeds of each preference's return (the paper's "average Pareto front")."""
    first = reports[0]
    returns = np.mean([r.returns for r in reports], axis=0)
    data = np.mean([r.data for r in reports], axis=0)
    battery = np.mean([r.battery for r in reports], axis=0)
    arrived = np.mean([r.arrived for r in reports], axis=0)
    weights = first.weights if first.weights is not None else preference_grid()
    return FrontReport(name, weights, returns, data, battery, arrived, indicators(returns, weights))


def summary_table(curves: list[dict], averaged: dict[str, FrontReport], references: list[FrontReport],
                  steps: int) -> list[dict]:
    planner = next((r for r in references if r.name == "Planner"), None)
    rows = []
    for name, front in averaged.items():
        finals = [r for r in curves if r["algorithm"] == name and r["step"] >= steps]
        train_s = np.array([r["train_s"] for r in finals], float)
        hv = np.array([r["greedy_hypervolume"] for r in finals], float)
        rows.append({"algorithm": front.name, "key": name, "seeds": len(finals),
                     "train_s_mean": float(train_s.mean()), "train_s_std": float(train_s.std()),
                     "steps_per_s": float(steps / train_s.mean()) if train_s.mean() > 0 else float("nan"),
                     "hv_mean": float(hv.mean()), "hv_std": float(hv.std()),
                     "eum_mean": float(np.mean([r["greedy_eum"] for r in finals])),
                     "sparsity_mean": float(np.mean([r["greedy_sparsity"] for r in finals])),
                     "front_hv": front.metrics["hypervolume"],
                     "planner_gap": (front.metrics["hypervolume"] / planner.metrics["hypervolume"]
                                     if planner is not None else float("nan"))})
    tau = next((r for r in rows if r["key"] == "mosac-tau"), None)
    for r in rows:
        r["speed_vs_mosac_tau"] = (tau["steps_per_s"] / r["steps_per_s"]) if tau else float("nan")
    for ref in references:
        rows.append({"algorithm": ref.name, "key": ref.name.lower(), "seeds": 0, "front_hv": ref.metrics["hypervolume"],
                     "hv_mean": ref.metrics["hypervolume"], "sparsity_mean": ref.metrics.get("sparsity", float("nan")),
                     "planner_gap": (ref.metrics["hypervolume"] / planner.metrics["hypervolume"]
                                     if planner is not None else float("nan"))})
    return rows


COLUMNS = ["algorithm", "seeds", "train_s_mean", "train_s_std", "steps_per_s", "speed_vs_mosac_tau", "hv_mean",
           "hv_std", "eum_mean", "sparsity_mean", "front_hv", "planner_gap"]


def _write_table(out: Path, table: list[dict], steps: int, seeds: list[int], placements: int, wall: float) -> None:
    with open(out / "table.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(table)
    fmt = lambda v, f: "–" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, f)  # noqa
    lines = [f"Training budget {steps:,} environment steps per run, seeds {seeds}, greedy policies evaluated on "
             f"{placements} held-out placements × 101 preferences; whole comparison {wall / 60:.1f} min on this "
             f"machine.", "",
             "| algorithm | training wall-clock (s), mean ± std | env-steps/s | MOSAC-τ's throughput ÷ this | "
             "HV (mean ± std over seeds) | EUM | Sparsity | HV of the mean front | HV / HV_planner |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        if r.get("seeds"):
            lines.append(f"| {r['algorithm']} | {fmt(r['train_s_mean'], '.1f')} ± {fmt(r['train_s_std'], '.1f')} | "
                         f"{fmt(r['steps_per_s'], '.1f')} | {fmt(r['speed_vs_mosac_tau'], '.2f')} | "
                         f"{fmt(r['hv_mean'], '.3f')} ± {fmt(r['hv_std'], '.3f')} | {fmt(r['eum_mean'], '.3f')} | "
                         f"{fmt(r['sparsity_mean'], '.4f')} | {fmt(r['front_hv'], '.3f')} | "
                         f"{fmt(r['planner_gap'], '.2f')} |")
        else:
            lines.append(f"| {r['algorithm']} (reference) | – | – | – | – | – | {fmt(r['sparsity_mean'], '.4f')} | "
                         f"{fmt(r['front_hv'], '.3f')} | {fmt(r['planner_gap'], '.2f')} |")
    (out / "table.md").write_text("\n".join(lines) + "\n")


def _write_curves(path: Path, curves: list[dict]) -> None:
    keys = ["algorithm", "seed", "step", "train_s", "updates", "greedy_hypervolume", "greedy_eum", "greedy_eu_max",
            "greedy_sparsity"]
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(curves)


def _write_fronts(path: Path, reports: list[FrontReport]) -> None:
    write_front_csv(path, reports)
