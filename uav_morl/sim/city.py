"""The city: a Manhattan-like height map on a 5 m grid (DESIGN.md §2).

Layout, generated from a seed:

* **avenues** 60 m wide, centred every 200 m along both axes (so the area's borders are half avenues), leaving
  140 m × 140 m blocks;
* each block is split along each axis, with probability ``street_probability``, by a 20 m **street** at a
  random offset that keeps both lots at least 50 m wide;
* each lot holds, with probability ``building_probability``, one **building** whose footprint is the lot less
  a random 0–5 m setback per side (never under 50 m a side) and whose height is drawn from {5, 10, …, 50} m;
  lots without a building are plazas.

Cells with height 0 are *free*: roads, plazas and setbacks, where ground devices may stand. The city is data:
``uav-morl city --seed S`` writes it as ``params/city.npz`` (a plain ``uint8`` array, loaded with
``allow_pickle=False``).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uav_morl import UserError

CELL = 5.0
"""Side of a height-map cell, m."""
FORMAT_VERSION = 1


class CityFileError(UserError, ValueError):
    """A ``city_file`` that is not a city."""


@dataclass(frozen=True)
class CityLayout:
    """Generator parameters (metres unless noted)."""

    avenue_spacing: float = 200.0
    avenue_width: float = 60.0
    street_width: float = 20.0
    min_footprint: float = 50.0
    max_setback: float = 5.0
    min_height: float = 5.0
    max_height: float = 50.0
    street_probability: float = 0.75
    building_probability: float = 0.85


@dataclass(frozen=True)
class City:
    """Building heights ``heights[ix, iy]`` (m) of the cells ``[ix·5, ix·5+5) × [iy·5, iy·5+5)``."""

    heights: np.ndarray
    seed: int = -1

    def __post_init__(self) -> None:
        if self.heights.ndim != 2:
            raise ValueError(f"city heights must be a 2-D array, got shape {self.heights.shape}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights.shape

    @property
    def extent(self) -> tuple[float, float]:
        return self.shape[0] * CELL, self.shape[1] * CELL

    @property
    def free_mask(self) -> np.ndarray:
        return self.heights == 0

    def free_cells(self) -> np.ndarray:
        """Indices ``(ix, iy)`` of the free cells, shape (F, 2), in a fixed (row-major) order."""
        return np.argwhere(self.free_mask)

    @staticmethod
    def cell_centres(cells: np.ndarray) -> np.ndarray:
        """Ground coordinates (x, y) of the centres of ``cells`` (F, 2)."""
        return (np.asarray(cells, dtype=np.float64) + 0.5) * CELL

    def buildings(self) -> list[tuple[int, int, int, int, float]]:
        """Axis-aligned boxes ``(ix0, iy0, ix1, iy1, height)`` (cells, end exclusive) covering the buildings.

        Found by growing rectangles of equal height; used for drawing (Rerun, markers) only.
        """
        seen = np.zeros(self.shape, dtype=bool)
        boxes = []
        h = self.heights
        for ix, iy in np.argwhere(h > 0):
            if seen[ix, iy]:
                continue
            height = h[ix, iy]
            iy1 = iy
            while iy1 < self.shape[1] and h[ix, iy1] == height and not seen[ix, iy1]:
                iy1 += 1
            ix1 = ix
            while ix1 < self.shape[0] and np.all(h[ix1, iy:iy1] == height) and not np.any(seen[ix1, iy:iy1]):
                ix1 += 1
            seen[ix:ix1, iy:iy1] = True
            boxes.append((int(ix), int(iy), int(ix1), int(iy1), float(height)))
        return boxes

    # --- persistence --------------------------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        np.savez_compressed(path, heights=self.heights.astype(np.uint8), cell=np.float64(CELL),
                            seed=np.int64(self.seed), version=np.int64(FORMAT_VERSION))

    @classmethod
    def load(cls, path: str | Path) -> "City":
        """The city of an ``.npz`` written by :meth:`save`; a file that is not one is a :class:`CityFileError`
        saying so (NumPy's own message for, say, a text file speaks of pickled data)."""
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"city file not found: {path} (create it with `uav-morl city --seed S`)")
        what = f"{path} is not a city file (an .npz of heights, cell, seed and version written by `uav-morl city`)"
        with open(path, "rb") as fh:
            if fh.read(4) != b"PK\x03\x04":
                raise CityFileError(f"{what}: it is not an .npz archive")
        try:
            with np.load(path, allow_pickle=False) as data:
                missing = [k for k in ("heights", "cell", "seed", "version") if k not in data.files]
                if missing:
                    raise CityFileError(f"{what}: it lacks {', '.join(missing)}")
                version, cell, heights = int(data["version"]), float(data["cell"]), data["heights"]
                seed = int(data["seed"])
        except CityFileError:
            raise
        except Exception as err:                     # a broken archive, an array of objects, ...
            raise CityFileError(f"{what}: {type(err).__name__}: {str(err)[:80]}") from None
        if version != FORMAT_VERSION or cell != CELL:
            raise CityFileError(f"{path}: city format version {version}, cell {cell} m; expected version "
                                f"{FORMAT_VERSION}, cell {CELL} m")
        if heights.ndim != 2 or heights.dtype.kind not in "uif" or not np.all(np.isfinite(heights)) \
                or heights.min(initial=0) < 0:
            raise CityFileError(f"{what}: its heights are not a 2-D array of non-negative numbers")
        return cls(heights=heights.astype(np.float64), seed=seed)

    # --- generation ---------------------------------------------------------------------------------------
    @classmethod
    def generate(cls, seed: int, area: tuple[float, float] = (600.0, 800.0),
                 layout: CityLayout = CityLayout()) -> "City":
        """A Manhattan-like city drawn from ``seed`` (see the module docstring)."""
        nx, ny = (int(round(a / CELL)) for a in area)
        if abs(nx * CELL - area[0]) > 1e-9 or abs(ny * CELL - area[1]) > 1e-9:
            raise ValueError(f"city area {area!r} is not a multiple of the {CELL} m cell")
        rng = np.random.default_rng(seed)
        heights = np.zeros((nx, ny), dtype=np.float64)
        x_blocks = _blocks(area[0], layout)
        y_blocks = _blocks(area[1], layout)
        for bx0, bx1 in x_blocks:
            for by0, by1 in y_blocks:
                for lx0, lx1 in _lots(bx0, bx1, layout, rng):
                    for ly0, ly1 in _lots(by0, by1, layout, rng):
                        if rng.random() >= layout.building_probability:
                            continue
                        fx0, fx1 = _footprint(lx0, lx1, layout, rng)
                        fy0, fy1 = _footprint(ly0, ly1, layout, rng)
                        levels = int((layout.max_height - layout.min_height) // CELL) + 1
                        height = layout.min_height + CELL * rng.integers(levels)
                        heights[_cell(fx0):_cell(fx1), _cell(fy0):_cell(fy1)] = height
        return cls(heights=heights, seed=seed)


def _cell(metres: float) -> int:
    return int(round(metres / CELL))


def _blocks(extent: float, layout: CityLayout) -> list[tuple[float, float]]:
    """Intervals between avenues centred on multiples of ``avenue_spacing``."""
    half = layout.avenue_width / 2
    blocks = []
    centre = 0.0
    while centre < extent:
        lo, hi = centre + half, min(centre + layout.avenue_spacing - half, extent)
        if hi - lo >= layout.min_footprint:
            blocks.append((lo, hi))
        centre += layout.avenue_spacing
    return blocks


def _lots(lo: float, hi: float, layout: CityLayout, rng: np.random.Generator) -> list[tuple[float, float]]:
    """A block's extent along one axis, split by a street when the draw and the room allow."""
    room = hi - lo - layout.street_width - 2 * layout.min_footprint
    if room < 0 or rng.random() >= layout.street_probability:
        return [(lo, hi)]
    offset = CELL * rng.integers(int(room // CELL) + 1)
    cut = lo + layout.min_footprint + offset
    return [(lo, cut), (cut + layout.street_width, hi)]


def _footprint(lo: float, hi: float, layout: CityLayout, rng: np.random.Generator) -> tuple[float, float]:
    """A lot less a setback on each side, never under ``min_footprint``."""
    spare = hi - lo - layout.min_footprint
    steps = int(min(layout.max_setback, spare / 2) // CELL) + 1
    return lo + CELL * rng.integers(steps), hi - CELL * rng.integers(steps)
