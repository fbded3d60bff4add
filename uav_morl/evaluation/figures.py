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


def _on_grid(runs: list[tuple[np.ndarray, np.ndarray]], points: int = 60) -> tuple[np.ndarray, np.ndarray,
                                                                                    np.ndarray]:
    """Runs evaluated at their own x (steps or seconds) → mean and std over runs on a common grid, up to where the
    shortest run ends (each run interpolated linearly between its evaluations)."""
    end = min(x[-1] for x, _ in runs)
    start = max(x[0] for x, _ in runs)
    grid = np.linspace(start, end, points) if end > start else np.array([end])
    values = np.array([np.interp(grid, x, y) for x, y in runs])
    return grid, values.mean(axis=0), values.std(axis=0)


def comparison_curves_figure(path: str | Path, curves: list[dict], labels: dict[str, str], title: str = "",
                             references: dict[str, float] | None = None) -> Path:
    """The paper's Fig. 1: greedy HV, EUM and Sparsity against environment steps (top) and against minutes of
    training wall-clock (bottom), mean ± std over seeds (each seed interpolated between its evaluations); the
    references' hypervolumes (Naive, the Planner) as horizontal lines."""
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.2))
    algorithms = list(dict.fromkeys(r["algorithm"] for r in curves))
    for name in algorithms:
        rows = [r for r in curves if r["algorithm"] == name]
        seeds = list(dict.fromkeys(r["seed"] for r in rows))
        by_seed = [sorted((r for r in rows if r["seed"] == seed), key=lambda r: r["step"]) for seed in seeds]
        colour = None
        for axes_row, x_key, scale in ((axes[0], "step", 1.0), (axes[1], "train_s", 1 / 60)):
            for ax, key in zip(axes_row, ("hypervolume", "eum", "sparsity")):
                runs = [(np.array([r[x_key] for r in run], float) * scale, np.array([r[f"greedy_{key}"] for r in run],
                                                                                     float)) for run in by_seed]
                grid, mean, std = _on_grid(runs)
                seeds_said = f"{len(runs)} seed" + ("s" if len(runs) > 1 else "")
                line, = ax.plot(grid, mean, label=f"{labels.get(name, name)} ({seeds_said})", color=colour)
                colour = line.get_color()
                ax.fill_between(grid, mean - std, mean + std, color=colour, alpha=0.15)
    for ref_name, hv in (references or {}).items():
        for ax in axes[:, 0]:
            ax.axhline(hv, color="grey" if ref_name == "Naive" else "black", ls="--" if ref_name == "Naive" else ":",
                       lw=1, label=ref_name)
    for axes_row, x_label in ((axes[0], "environment steps"), (axes[1], "training wall-clock (min)")):
        for ax, key in zip(axes_row, ("hypervolume", "EUM", "sparsity")):
            ax.set_xlabel(x_label)
            ax.set_title(key)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def comparison_fronts_figure(path: str | Path, fronts: Sequence[FrontReport], references: Sequence[FrontReport],
                             title: str = "") -> Path:
    """The paper's Fig. 2: each algorithm's mean final front beside the Naive rule and the Planner."""
    return front_figure(path, list(fronts) + list(references), title=title)
