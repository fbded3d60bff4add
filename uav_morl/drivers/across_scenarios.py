"""``uav-morl across``: policies measured scenario by scenario — against K, the city and the battery — each beside
Naive and the full-knowledge planner.

For every scenario and every placement (held-out seeds from ``seed_base``) the policy's greedy front over W_test,
Naive's and the planner's are computed on that placement alone; a row gives, over the placements, the mean and
the standard deviation of the policy's hypervolume as a fraction of the planner's on the same placement, and of
its data share at w = (1, 0) beside the planner's. It also gives the evaluation protocol's figure over the same
placements (DESIGN §4, what ``uav-morl evaluate`` reports): the hypervolume of the front of each w's returns
averaged over the placements, as a fraction of the planner's averaged the same way. The two differ: one
placement's front is a few tours, and Naive's K + 1 rules come close to it there (100 % ± 0 at K = 2), while
averaged over placements Naive's fixed rules fall behind answers that adapt to each placement (75 % at K = 6). A policy that does not answer for a scenario (a specialist away
from its own, a generalist outside its family) is left out of that scenario's rows, with the reason.

The scenarios: the base scenario with K in ``ks``, with each city of ``city_seeds`` (``uav-morl city --seed``),
and with each battery of ``batteries``. Writes ``across.csv``, ``across.md`` and ``across.png`` (the ratio against
each axis, a line a policy, the spread shaded).

With ``choose`` (``uav-morl across --choose``) it also picks one of the policies, on placements kept for choosing:
among those that answer in every scenario of the sweep, the highest :func:`score`, the mean over the scenarios of
the protocol's hypervolume ratio and of the data ratio at w = (1, 0), each a fraction of the planner's; it writes
``choice.json`` (the rule, every policy's score) and copies the chosen checkpoint to ``policy.pt``.
"""

import csv
import json
import shutil
import textwrap
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from uav_morl import UserError
from uav_morl.evaluation.fronts import EVAL_SEED_BASE, FrontReport, evaluate_preference_policy, indicators
from uav_morl.learn.checkpoint import CheckpointMismatch
from uav_morl.learn.policy import MosacPolicy
from uav_morl.references.naive import evaluate_naive
from uav_morl.references.planner import evaluate_planner
from uav_morl.scenario import Scenario
from uav_morl.sim.family import city_of_seed
from uav_morl.sim.world import world_for

KS = (3, 5, 6, 9, 10, 12, 16)
CITY_SEEDS = (101, 102, 103)
BATTERIES = (70.0, 90.0, 110.0, 130.0, 150.0)
NAIVE = "Naive"
PLANNER = "planner"


@dataclass
class Row:
    axis: str                  # "K", "city seed" or "battery"
    value: float
    learner: str
    hv_ratio: float            # mean over placements of HV(front) / HV(planner's front), same placement
    hv_ratio_std: float
    data_end: float            # mean data share at w = (1, 0) (Naive: at N = K)
    data_end_std: float
    planner_data_end: float
    placements: int
    mean_front_hv_ratio: float   # HV of the front of returns averaged over the placements / the planner's so averaged

    @property
    def data_ratio(self) -> float:
        """The data share at w = (1, 0) as a fraction of the planner's."""
        return self.data_end / self.planner_data_end if self.planner_data_end > 0 else float("nan")


def scenarios(base: Scenario, ks=KS, city_seeds=CITY_SEEDS, batteries=BATTERIES) -> list[tuple[str, float, Scenario]]:
    """The sweep: K, then the cities, then the batteries, one axis at a time from ``base``."""
    out = [("K", float(k), base.replace(num_devices=int(k))) for k in ks]
    out += [("city seed", float(s), base.replace(city_file=str(city_of_seed(int(s), (base.area_x, base.area_y)))))
            for s in city_seeds]
    out += [("battery", float(b), base.replace(battery_capacity=float(b))) for b in batteries]
    return out


def data_end(report: FrontReport) -> float:
    """The data share at w = (1, 0); for Naive's rule family, its most data (N = K)."""
    return report.ends()[0] if report.weights is not None else float(report.returns[:, 0].max())


def across(policies: dict[str, str | Path], sweep: list[tuple[str, float, Scenario]], placements: int = 10,
           seed_base: int = EVAL_SEED_BASE, log: Callable[[str], object] = print,
           homing: bool = False) -> tuple[list[Row], dict[str, str]]:
    """Rows for every scenario of ``sweep`` and every policy (and Naive); the reasons a policy was left out. With
    ``homing`` every policy flies the shortest route home once every buffer is empty (:mod:`uav_morl.sim.homing`)."""
    rows, skipped = [], {}
    first = world_for(sweep[0][2])
    for axis, value, scenario in sweep:
        world = first.under(scenario)             # the same city's tables, not loaded again for another K or b0
        learners: dict[str, Callable] = {}
        for name, path in policies.items():
            try:
                learners[name] = MosacPolicy.load(path, scenario, greedy=True, homing=homing).act_batch
            except CheckpointMismatch as err:
                skipped[f"{name} at {axis} {value:g}"] = str(err)
        ratios: dict[str, list[float]] = {n: [] for n in [*learners, NAIVE]}
        ends: dict[str, list[float]] = {n: [] for n in ratios}
        planner_ends = []
        returns: dict[str, list[np.ndarray]] = {n: [] for n in [*ratios, PLANNER]}
        for p in range(placements):
            seed = seed_base + p
            planner = evaluate_planner(world, placements=1, seed_base=seed)
            hv = planner.metrics["hypervolume"]
            planner_ends.append(data_end(planner))
            returns[PLANNER].append(planner.returns)
            reports = {n: evaluate_preference_policy(world, act, n, placements=1, seed_base=seed)
                       for n, act in learners.items()}
            reports[NAIVE] = evaluate_naive(world, placements=1, seed_base=seed)
            for n, r in reports.items():
                ratios[n].append(r.metrics["hypervolume"] / hv if hv > 0 else float("nan"))
                ends[n].append(data_end(r))
                returns[n].append(r.returns)
        mean_hv = {n: indicators(np.mean(rs, axis=0), None)["hypervolume"] for n, rs in returns.items()}
        for n in ratios:
            rows.append(Row(axis, value, n, float(np.mean(ratios[n])), float(np.std(ratios[n])),
                            float(np.mean(ends[n])), float(np.std(ends[n])), float(np.mean(planner_ends)),
                            placements, mean_hv[n] / mean_hv[PLANNER] if mean_hv[PLANNER] > 0 else float("nan")))
        log(f"{axis} {value:g}: " + ", ".join(f"{r.learner} {r.hv_ratio:.1%} ± {r.hv_ratio_std:.1%}"
                                               for r in rows if (r.axis, r.value) == (axis, value)))
    return rows, skipped


def write(out: str | Path, rows: list[Row], skipped: dict[str, str], title: str = "",
          run: dict | None = None) -> list[Path]:
    """``across.csv``, ``across.md``, ``across.png``, ``skipped.json``; and ``across.json``: what ran (``run``: the
    policies, placements and seeds), so that the table can be re-run."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "across.json").write_text(json.dumps({**(run or {}), "title": title}, indent=1))
    with open(out / "across.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=[*asdict(rows[0]), "data_ratio"])
        writer.writeheader()
        writer.writerows({**asdict(r), "data_ratio": r.data_ratio} for r in rows)
    lines = [f"# {title}" if title else "# Across scenarios", "",
             "HV / planner's: each placement's front against the planner's there, mean ± std over the placements; "
             "mean front: the protocol's, each w's returns averaged over the placements first; data: the share "
             "collected at w = (1, 0) (Naive: N = K), mean ± std, beside the planner's.", "",
             "| axis | value | learner | HV / planner's | HV of the mean front / planner's | data at w = (1, 0) | "
             "planner's data | data / planner's | placements |",
             "|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r.axis} | {r.value:g} | {r.learner} | {r.hv_ratio:.1%} ± {r.hv_ratio_std:.1%} | "
              f"{r.mean_front_hv_ratio:.1%} | {r.data_end:.1%} ± {r.data_end_std:.1%} | {r.planner_data_end:.1%} | "
              f"{r.data_ratio:.1%} | {r.placements} |" for r in rows]
    if skipped:
        lines += ["", "Left out:", ""] + [f"- {k}: {v}" for k, v in skipped.items()]
    (out / "across.md").write_text("\n".join(lines) + "\n")
    (out / "skipped.json").write_text(json.dumps(skipped, indent=1))
    return [out / "across.csv", out / "across.md", out / "across.json", _figure(out / "across.png", rows, title)]


def score(rows: list[Row], learner: str) -> float:
    """The choosing rule's figure: over the scenarios, the mean of (mean-front HV ratio + data ratio) / 2."""
    mine = [r for r in rows if r.learner == learner]
    if not mine:
        raise ValueError(f"no rows for policy {learner!r}")
    return float(np.mean([(r.mean_front_hv_ratio + r.data_ratio) / 2 for r in mine]))


def choose(out: str | Path, rows: list[Row], policies: dict[str, str | Path]) -> tuple[str, dict[str, float]]:
    """The policy of the highest :func:`score` among those answering in every scenario of ``rows``; writes
    ``choice.json`` and ``policy.pt`` (a copy of its checkpoint) in ``out``; returns its name and every answering
    policy's score."""
    out = Path(out)
    cells = {(r.axis, r.value) for r in rows}
    answering = [n for n in policies if {(r.axis, r.value) for r in rows if r.learner == n} == cells]
    if not answering:
        raise UserError(f"--choose: no policy of {', '.join(policies)} answers in every scenario of the sweep "
                        f"(one trained for one scenario answers only there): none to choose")
    scores = {n: score(rows, n) for n in answering}
    chosen = max(answering, key=lambda n: (scores[n], -answering.index(n)))   # a tie: the first named
    out.mkdir(parents=True, exist_ok=True)
    (out / "choice.json").write_text(json.dumps({
        "rule": "among the policies answering in every scenario, the highest mean over the scenarios of "
                "(HV of the mean front / planner's + data at w = (1, 0) / planner's) / 2; a tie: the first named",
        "scenarios": len(cells), "placements": rows[0].placements, "scores": scores,
        "left_out": sorted(set(policies) - set(answering)), "chosen": chosen, "checkpoint": str(policies[chosen]),
    }, indent=1))
    shutil.copyfile(policies[chosen], out / "policy.pt")
    return chosen, scores


def _figure(path: Path, rows: list[Row], title: str) -> Path:
    """Top: the hypervolume ratio (per placement, mean ± std shaded; the protocol's mean-front ratio as open
    marks); bottom: the data share at w = (1, 0) over the planner's. One column an axis of the sweep."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes_names = list(dict.fromkeys(r.axis for r in rows))
    fig, axes = plt.subplots(2, len(axes_names), figsize=(4.2 * len(axes_names), 6.6), squeeze=False,
                             sharey="row")
    colours = {}
    for col, axis in enumerate(axes_names):
        top, bottom = axes[0][col], axes[1][col]
        for learner in dict.fromkeys(r.learner for r in rows):
            mine = [r for r in rows if r.axis == axis and r.learner == learner]
            if not mine:
                continue
            x = np.array([r.value for r in mine])
            if axis == "city seed":
                x = np.arange(len(mine))
                for ax in (top, bottom):
                    ax.set_xticks(x, [f"{r.value:g}" for r in mine])
            y, s = np.array([r.hv_ratio for r in mine]), np.array([r.hv_ratio_std for r in mine])
            style = dict(linestyle="--", color="grey") if learner == NAIVE else \
                ({"color": colours[learner]} if learner in colours else {})
            (line,) = top.plot(x, y, marker="o", label=learner, **style)
            colours.setdefault(learner, line.get_color())
            top.fill_between(x, y - s, y + s, alpha=0.15, color=line.get_color())
            top.plot(x, [r.mean_front_hv_ratio for r in mine], linestyle="none", marker="o", mfc="none",
                     color=line.get_color())
            bottom.plot(x, [r.data_ratio for r in mine], marker="s", color=line.get_color(),
                        linestyle=line.get_linestyle(), label=learner)
        for ax in (top, bottom):
            ax.axhline(1.0, color="black", linewidth=0.8)
            ax.axhline(0.95, color="black", linewidth=0.6, linestyle=":")
            ax.grid(alpha=0.3)
        bottom.set_xlabel(axis)
        finite = [r for r in rows if np.isfinite(r.data_ratio)]
        top.set_ylim(min([0.5] + [min(r.hv_ratio - r.hv_ratio_std, r.mean_front_hv_ratio) - 0.05 for r in rows]),
                     max([1.1] + [r.hv_ratio + r.hv_ratio_std + 0.05 for r in rows]))
        bottom.set_ylim(min([0.5] + [r.data_ratio - 0.05 for r in finite]),
                        max([1.1] + [r.data_ratio + 0.05 for r in finite]))
    axes[0][0].set_ylabel("hypervolume / planner's\n(filled: per placement; open: mean front)")
    axes[1][0].set_ylabel("data at w = (1, 0) / planner's")
    axes[0][0].legend(fontsize=8)
    if title:       # wrapped to the figure's width: a long list of learners stays readable
        fig.suptitle(textwrap.fill(title, width=int(9 * fig.get_figwidth())))     # about 9 characters an inch
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
