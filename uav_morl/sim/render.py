"""Pictures of the world: the height map with start, destination, devices and UAV paths (matplotlib, Agg)."""

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uav_morl.sim.world import World  # noqa: E402


def draw_map(ax, world: World, devices: np.ndarray | None = None, paths: Sequence[np.ndarray] = (),
             labels: Sequence[str] | None = None, remaining: np.ndarray | None = None) -> None:
    """Draw the city's heights, p_I, p_F, devices (shaded by data left) and paths on ``ax``."""
    s = world.scenario
    heights = np.ma.masked_equal(world.city.heights.T, 0.0)     # free cells (roads, plazas) stay white
    cmap = plt.get_cmap("Greys").with_extremes(bad="white")
    image = ax.imshow(heights, origin="lower", extent=(0, s.area_x, 0, s.area_y), cmap=cmap, vmin=-10, vmax=55,
                      interpolation="nearest")
    ax.figure.colorbar(image, ax=ax, fraction=0.035, label="building height (m)", ticks=[5, 10, 20, 30, 40, 50])
    colours = plt.cm.tab10.colors
    for n, path in enumerate(paths):
        path = np.asarray(path)
        label = labels[n] if labels is not None else None
        ax.plot(path[:, 0], path[:, 1], "-o", ms=2.5, lw=1.6, color=colours[n % 10], label=label)
    if devices is not None:
        fill = np.ones(len(devices)) if remaining is None else np.asarray(remaining) / s.initial_data
        ax.scatter(devices[:, 0], devices[:, 1], c=fill, cmap="RdYlGn_r", vmin=0, vmax=1, s=70, marker="^",
                   edgecolors="black", zorder=5, label="devices (red: data left)")
        for k, (x, y) in enumerate(devices):
            ax.annotate(str(k), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=8)
    ax.scatter(*s.start, marker="s", s=90, color="tab:blue", edgecolors="black", zorder=6, label="start $p_I$")
    ax.scatter(*s.destination, marker="*", s=180, color="gold", edgecolors="black", zorder=6,
               label="destination $p_F$")
    ax.set_xlim(0, s.area_x)
    ax.set_ylim(0, s.area_y)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """Lay out, write (creating the folder) and close a figure."""
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def save_map(path: str | Path, world: World, devices: np.ndarray | None = None,
             paths: Sequence[np.ndarray] = (), labels: Sequence[str] | None = None,
             remaining: np.ndarray | None = None, title: str = "") -> Path:
    fig, ax = plt.subplots(figsize=(6.2, 7.2))
    draw_map(ax, world, devices, paths, labels, remaining)
    ax.set_title(title, fontsize=10)
    return save_figure(fig, path)


def mission_image(world: World, devices: np.ndarray, paths: Sequence[np.ndarray],
                  remaining: np.ndarray | None = None) -> np.ndarray:
    """The map as an RGB array (for ``render_mode="rgb_array"``)."""
    fig, ax = plt.subplots(figsize=(5, 6))
    draw_map(ax, world, devices, paths, remaining=remaining)
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return rgb
