"""The city generator against DESIGN.md §2: grid, avenues, streets, footprints, heights, seeding."""

from collections import deque

import numpy as np
import pytest

from uav_morl.sim.city import CELL, City


def _components(occupied: np.ndarray) -> list[np.ndarray]:
    """4-connected components of the True cells, as arrays of (ix, iy)."""
    seen = np.zeros_like(occupied, dtype=bool)
    parts = []
    for start in map(tuple, np.argwhere(occupied)):
        if seen[start]:
            continue
        seen[start] = True
        queue, cells = deque([start]), []
        while queue:
            ix, iy = queue.popleft()
            cells.append((ix, iy))
            for nx, ny in ((ix + 1, iy), (ix - 1, iy), (ix, iy + 1), (ix, iy - 1)):
                if 0 <= nx < occupied.shape[0] and 0 <= ny < occupied.shape[1] and occupied[nx, ny] \
                        and not seen[nx, ny]:
                    seen[nx, ny] = True
                    queue.append((nx, ny))
        parts.append(np.array(cells))
    return parts


@pytest.mark.parametrize("seed", [0, 1, 2024])
def test_generated_city_follows_the_layout(seed):
    city = City.generate(seed)
    h = city.heights
    assert city.shape == (120, 160) and city.extent == (600.0, 800.0)
    built = h[h > 0]
    assert built.min() >= 5 and built.max() <= 50
    assert np.all(np.isin(built, np.arange(5, 51, 5)))
    # avenues: 60 m wide, centred every 200 m, along both axes, are free of buildings
    x = (np.arange(120) + 0.5) * CELL
    y = (np.arange(160) + 0.5) * CELL
    on_avenue_x = (x % 200 < 30) | (x % 200 > 170)
    on_avenue_y = (y % 200 < 30) | (y % 200 > 170)
    assert not h[on_avenue_x, :].any() and not h[:, on_avenue_y].any()
    # each building is one rectangle of one height, at least 50 m a side, separated from the others
    parts = _components(h > 0)
    assert len(parts) >= 12
    for cells in parts:
        ix0, iy0 = cells.min(axis=0)
        ix1, iy1 = cells.max(axis=0) + 1
        assert len(cells) == (ix1 - ix0) * (iy1 - iy0), "building footprint is not a rectangle"
        assert (ix1 - ix0) * CELL >= 50 and (iy1 - iy0) * CELL >= 50
        assert len(np.unique(h[ix0:ix1, iy0:iy1])) == 1


def test_streets_split_some_blocks():
    # with street probability 0.75 over 12 blocks x 2 axes, a city with no split block is (1/4)^24 unlikely
    city = City.generate(5)
    assert len(_components(city.heights > 0)) > 12


def test_seeded_and_varied():
    assert np.array_equal(City.generate(3).heights, City.generate(3).heights)
    assert not np.array_equal(City.generate(3).heights, City.generate(4).heights)


def test_save_load_round_trip(tmp_path):
    city = City.generate(11)
    city.save(tmp_path / "c.npz")
    back = City.load(tmp_path / "c.npz")
    assert back.seed == 11 and np.array_equal(back.heights, city.heights)


def test_default_city_is_the_committed_seed(scenario):
    city = City.load(scenario.city_path)
    assert np.array_equal(city.heights, City.generate(city.seed).heights)


def test_buildings_cover_exactly_the_built_cells():
    city = City.generate(8)
    cover = np.zeros(city.shape)
    for ix0, iy0, ix1, iy1, height in city.buildings():
        assert not cover[ix0:ix1, iy0:iy1].any()
        cover[ix0:ix1, iy0:iy1] = height
    assert np.array_equal(cover, city.heights)


def test_missing_file_says_how_to_make_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="uav-morl city --seed"):
        City.load(tmp_path / "nope.npz")
