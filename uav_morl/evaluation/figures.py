"""Figures of the evaluation: Pareto fronts (the paper's Fig. 2), trajectories per preference (Fig. 3) and
training curves (Fig. 1)."""

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uav_morl.evaluation.fronts import FrontReport  # noqa: E402
from uav_morl.sim.render import save_figure  # noqa: E402


def front_figure(path: str | Path, reports: Sequence[FrontReport], title: str = "") -> Path:
    """Data collected against battery used, one series per report; non-dominated points joined."""
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    markers = ["o", "s", "^", "D", "v", "P", "X"]
    for n, report in enumerate(reports):
        points = np.stack([-report.returns[:, 1] * 100, report.returns[:, 0] * 100], axis=1)
        front = report.front()
        hv = report.metrics.get("hypervolume", float("nan"))
        ax.scatter(points[:, 0], points[:, 1], s=14, alpha=0.35, marker=markers[n % len(markers)])
        order = np.argsort(-front[:, 1])
        ax.plot(-front[order, 1] * 100, front[order, 0] * 100, marker=markers[n % len(markers)], ms=4,
                label=f"{report.name} (HV {hv:.3f})", color=ax.collections[-1].get_facecolor()[0][:3])
    ax.set_xlabel("battery used (% of b0)")
    ax.set_ylabel("data collected (% of Σ D0)")
    ax.set_xlim(0, 102)
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title or "Pareto fronts on held-out placements", fontsize=10)
    return save_figure(fig, path)


def curves_figure(path: str | Path, rows: list[dict], title: str = "") -> Path:
    """Greedy and stochastic HV / EUM / sparsity against training steps."""
    steps = np.array([r["step"] for r in rows])
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, key in zip(axes, ("hypervolume", "eum", "sparsity")):
        for mode in ("greedy", "stochastic"):
            ax.plot(steps, [r[f"{mode}_{key}"] for r in rows], marker=".", label=mode)
        ax.set_xlabel("environment steps")
        ax.set_title(key)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, dpi=110)


def comparison_curves_figure(path: str | Path, curves: list[dict], labels: dict[str, str], title: str = "") -> Path:
    """The paper's Fig. 1: greedy HV, EUM and Sparsity against environment steps, mean ± std over seeds."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    algorithms = list(dict.fromkeys(r["algorithm"] for r in curves))
    for name in algorithms:
        rows = [r for r in curves if r["algorithm"] == name]
        steps = sorted({r["step"] for r in rows})
        for ax, key in zip(axes, ("hypervolume", "eum", "sparsity")):
            values = [[r[f"greedy_{key}"] for r in rows if r["step"] == s] for s in steps]
            mean = np.array([np.mean(v) for v in values])
            std = np.array([np.std(v) for v in values])
            line, = ax.plot(steps, mean, marker=".", label=labels.get(name, name))
            ax.fill_between(steps, mean - std, mean + std, color=line.get_color(), alpha=0.15)
    for ax, key in zip(axes, ("hypervolume", "EUM", "sparsity")):
        ax.set_xlabel("environment steps")
        ax.set_title(key)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, dpi=110)


def comparison_fronts_figure(path: str | Path, fronts: Sequence[FrontReport], references: Sequence[FrontReport],
                             title: str = "") -> Path:
    """The paper's Fig. 2: each algorithm's mean final front beside the Naive rule and the Planner."""
    return front_figure(path, list(fronts) + list(references), title=title)
