"""Line of sight against an independent exact implementation, and the cached table."""

import numpy as np
import pytest

from uav_morl.sim.city import CELL, City
from uav_morl.sim.line_of_sight import compute_los_table, lattice_points, los_table, segment_is_clear


def reference_clear(heights, x0, y0, x1, y1, altitude):
    """Exact: split the segment at every grid-line crossing; each piece lies in one cell, entered at its start."""
    nx, ny = heights.shape
    ts = [0.0, 1.0]
    for start, end, n in ((x0, x1, nx), (y0, y1, ny)):
        if end != start:
            for b in range(n + 1):
                t = (b * CELL - start) / (end - start)
                if 0.0 < t < 1.0:
                    ts.append(t)
    ts = np.unique(ts)
    for t_in, t_out in zip(ts[:-1], ts[1:]):
        tm = 0.5 * (t_in + t_out)
        ix = min(int((x0 + tm * (x1 - x0)) // CELL), nx - 1)
        iy = min(int((y0 + tm * (y1 - y0)) // CELL), ny - 1)
        h = heights[ix, iy]
        if h > 0 and h >= altitude * t_in:
            return False
    return True


def test_hand_cases():
    heights = np.zeros((40, 10))
    heights[20, :] = 30.0            # a 30 m wall along x = 100..105 m
    # device at x = 52.5, UAV over x = 180 at 60 m: the segment crosses the wall at t = 47.5/127.5 -> 22.4 m < 30
    assert not segment_is_clear(heights, CELL, 52.5, 22.5, 180.0, 22.5, 60.0)
    # UAV over x = 120 (beyond the wall by 15 m): entry t = 47.5/67.5 -> 42.2 m > 30: clear
    assert segment_is_clear(heights, CELL, 52.5, 22.5, 120.0, 22.5, 60.0)
    # the same ray going the other way round is blocked or clear alike
    assert not segment_is_clear(heights, CELL, 152.5, 22.5, 20.0, 22.5, 60.0)
    # a device next to the wall, UAV right above it: clear (its own cell is free)
    assert segment_is_clear(heights, CELL, 97.5, 22.5, 100.0, 20.0, 60.0)
    # building exactly at the segment height blocks (height map >= segment height)
    h2 = np.zeros((40, 10))
    h2[10, :] = 30.0                 # cell x in [50, 55): entered at t = 47.5/95 = 0.5 -> z = 30
    assert not segment_is_clear(h2, CELL, 2.5, 22.5, 97.5, 22.5, 60.0)


def test_matches_exact_reference_on_random_links():
    city = City.generate(2024)
    rng = np.random.default_rng(0)
    free = City.cell_centres(city.free_cells())
    uav = lattice_points((31, 41), 20.0)
    blocked = 0
    for _ in range(3000):
        x0, y0 = free[rng.integers(len(free))]
        x1, y1 = uav[rng.integers(len(uav))]
        expected = reference_clear(city.heights, x0, y0, x1, y1, 60.0)
        assert segment_is_clear(city.heights, CELL, x0, y0, x1, y1, 60.0) == expected, (x0, y0, x1, y1)
        blocked += not expected
    assert 300 < blocked < 2700   # both outcomes are exercised


def test_table_entries_and_cache(world, tmp_path, monkeypatch):
    city = world.city
    free = City.cell_centres(city.free_cells())
    uav = lattice_points(world.scenario.lattice_shape, world.scenario.step_length)
    rng = np.random.default_rng(1)
    for f, u in zip(rng.integers(len(free), size=200), rng.integers(len(uav), size=200)):
        assert world.los[f, u] == segment_is_clear(city.heights, CELL, *free[f], *uav[u], 60.0)
    monkeypatch.setenv("UAV_MORL_CACHE", str(tmp_path))
    small = City(heights=city.heights[:40, :40].copy())
    first = los_table(small, 60.0, (11, 11), 20.0)
    assert len(list(tmp_path.glob("los-*.npy"))) == 1
    assert np.array_equal(first, los_table(small, 60.0, (11, 11), 20.0))
    assert np.array_equal(first, compute_los_table(small, 60.0, (11, 11), 20.0))


def test_altitude_must_clear_buildings():
    with pytest.raises(ValueError, match="does not clear the tallest building"):
        compute_los_table(City.generate(1), 40.0, (31, 41), 20.0)
