"""Line of sight between ground devices and UAV lattice points, against the city's height map.

A link is LoS when the 3-D segment from the device (on the ground, z = 0) to the UAV (z = h) passes through no
building: for every building cell it crosses, the segment's height where it *enters* the cell (the lowest point
of the segment over that cell, since the segment climbs towards the UAV) is above the building. A building whose
height equals the segment's height counts as blocking ("height map ≥ segment height", DESIGN.md §2). Cells are
walked exactly with a grid traversal (Amanatides & Woo); a segment through a cell corner visits the x-neighbour
first, a measure-zero choice.

Devices stand on free cells and the UAV on the c-lattice, so every possible link is known before any episode:
:func:`los_table` computes the table ``[free cell, lattice point]`` once per (city, altitude, lattice), which
makes a reset with a new placement a gather of K rows. It is cached on disk (``~/.cache/uav_morl``), and a cached
table is used only when it carries the content hash of the city and the lattice it was computed for and its own
checksum.
"""

import hashlib
import os
from pathlib import Path

import numba
import numpy as np

from uav_morl.sim.city import CELL, City

#: Bumped whenever the traversal changes, so cached tables of an older rule are not reused.
ALGORITHM_VERSION = 2


@numba.njit(cache=True)
def segment_is_clear(heights: np.ndarray, cell: float, x0: float, y0: float, x1: float, y1: float,
                     altitude: float) -> bool:
    """True when the segment from ground point (x0, y0, 0) to (x1, y1, altitude) clears every building."""
    nx, ny = heights.shape
    dx, dy = x1 - x0, y1 - y0
    ix, iy = int(x0 // cell), int(y0 // cell)
    end_ix = min(int(x1 // cell), nx - 1)
    end_iy = min(int(y1 // cell), ny - 1)
    step_x = 1 if dx > 0 else -1
    step_y = 1 if dy > 0 else -1
    # index of the next grid line crossed along each axis; crossing parameters are computed from it directly
    # (not accumulated), so t is exact to rounding and grazing cases are decided consistently
    line_x = ix + 1 if dx > 0 else ix
    line_y = iy + 1 if dy > 0 else iy
    t_entry = 0.0
    while True:
        if 0 <= ix < nx and 0 <= iy < ny:
            h = heights[ix, iy]
            if h > 0.0 and h >= altitude * t_entry:
                return False
        if ix == end_ix and iy == end_iy:
            return True
        t_x = (line_x * cell - x0) / dx if dx != 0.0 else np.inf
        t_y = (line_y * cell - y0) / dy if dy != 0.0 else np.inf
        if t_x <= t_y:
            t_entry = t_x
            ix += step_x
            line_x += step_x
        else:
            t_entry = t_y
            iy += step_y
            line_y += step_y
        if t_entry >= 1.0:
            return True


@numba.njit(parallel=True, cache=True)
def _table(heights, cell, devices_xy, uav_xy, altitude):
    out = np.empty((devices_xy.shape[0], uav_xy.shape[0]), dtype=np.bool_)
    for f in numba.prange(devices_xy.shape[0]):
        for u in range(uav_xy.shape[0]):
            out[f, u] = segment_is_clear(heights, cell, devices_xy[f, 0], devices_xy[f, 1],
                                         uav_xy[u, 0], uav_xy[u, 1], altitude)
    return out


def lattice_points(shape: tuple[int, int], step: float) -> np.ndarray:
    """(x, y) of every lattice point, index ``i * shape[1] + j`` for the point ``(i·c, j·c)``."""
    i, j = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    return np.stack([i.ravel() * step, j.ravel() * step], axis=1).astype(np.float64)


def compute_los_table(city: City, altitude: float, lattice_shape: tuple[int, int], step: float) -> np.ndarray:
    """Boolean LoS table ``[free cell (City.free_cells order), lattice point]``."""
    if altitude <= city.heights.max():
        raise ValueError(f"altitude {altitude} m does not clear the tallest building ({city.heights.max()} m)")
    devices = City.cell_centres(city.free_cells())
    return _table(city.heights, CELL, devices, lattice_points(lattice_shape, step), float(altitude))


def _cache_dir() -> Path:
    root = os.environ.get("UAV_MORL_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "uav_morl")
    return Path(root)


def los_table(city: City, altitude: float, lattice_shape: tuple[int, int], step: float) -> np.ndarray:
    """:func:`compute_los_table`, memoised on disk by a hash of the heights and the geometry.

    The cache file carries that hash and a SHA-256 of the table itself, and is used only when both match: a file
    replaced by another city's table, by zeros of the right shape, or cut short, is recomputed (a table of zeros
    had made every link NLoS, silently). Files of the older layout (the bare table) are not trusted either."""
    key = hashlib.sha256(city.heights.astype(np.uint8).tobytes())
    key.update(repr((ALGORITHM_VERSION, float(altitude), tuple(lattice_shape), float(step), CELL,
                     city.heights.shape)).encode())
    path = _cache_dir() / f"los-{key.hexdigest()[:20]}.npy"
    n_free, points = int(city.free_mask.sum()), lattice_shape[0] * lattice_shape[1]
    row = (points + 7) // 8
    if path.exists():
        try:
            stored = np.load(path, allow_pickle=False)
            head, packed = stored[:64].tobytes(), stored[64:]
            if (stored.dtype == np.uint8 and stored.ndim == 1 and packed.size == n_free * row
                    and head == key.digest() + hashlib.sha256(packed.tobytes()).digest()):
                return np.unpackbits(packed.reshape(n_free, row), axis=1, count=points).astype(bool)
        except (OSError, ValueError):
            pass  # a broken cache entry is recomputed below
    table = compute_los_table(city, altitude, lattice_shape, step)
    packed = np.packbits(table, axis=1).ravel()
    head = np.frombuffer(key.digest() + hashlib.sha256(packed.tobytes()).digest(), np.uint8)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with open(tmp, "wb") as fh:
            np.save(fh, np.concatenate([head, packed]), allow_pickle=False)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache only costs the recomputation next time
    return table
