"""The full-knowledge planner: every ordered subset flown, a front that dominates Naive's."""

import numpy as np

from uav_morl.references.naive import evaluate_naive
from uav_morl.evaluation.metrics import hypervolume
from uav_morl.references.planner import evaluate_planner, placement_front
from uav_morl.references.plans import plans, serving_cells
from uav_morl.sim.channel import ChannelParams, path_gain_db, snr_db
from uav_morl.sim.serving import serving_lattice


def test_plans_are_every_ordered_subset():
    assert len(plans(6)) == 1957 and plans(2) == [(), (0,), (1,), (0, 1), (1, 0)]


def test_serving_cells_are_lattice_points_with_the_best_mean_snr(world):
    cells = serving_cells(world, np.array([0, 500, 5000]))
    ni, nj = world.scenario.lattice_shape
    assert ((cells >= 0) & (cells < [ni, nj])).all()
    c = world.scenario.step_length
    xy = world.free_xy[[0, 500, 5000]]
    assert (np.abs(cells * c - xy).max(axis=1) <= 2 * c).all()        # next to the device, where SNR is best


def test_serving_lattice_is_the_point_of_best_mean_snr_by_the_channel_functions(world):
    """Against the scalar channel model, point by point: the best mean SNR, ties to the nearest."""
    s = world.scenario
    ch = ChannelParams.from_scenario(s)
    ni, nj = s.lattice_shape
    cells = np.random.default_rng(7).choice(len(world.free_cells), 12, replace=False)
    got = serving_lattice(world, cells, chunk=5)                  # chunks that do not divide the count
    for cell, (i, j) in zip(cells, got):
        dx, dy = world.free_xy[cell]
        best = (-np.inf, np.inf)
        for u in range(ni * nj):
            x, y = (u // nj) * s.step_length, (u % nj) * s.step_length
            d = float(np.sqrt((x - dx) ** 2 + (y - dy) ** 2 + s.altitude ** 2))
            snr = snr_db(path_gain_db(d, bool(world.los[cell, u]), 0.0, ch), ch)
            if snr > best[0] + 1e-9 or (abs(snr - best[0]) <= 1e-9 and d < best[1]):
                best, where = (snr, d), (u // nj, u % nj)
        assert (i, j) == where


def test_the_planner_front_dominates_naive_on_held_out_placements(world):
    s = world.scenario
    r = placement_front(world, 1_000_001)
    assert r["arrived"].all() and len(r["returns"]) == 1957
    assert r["returns"][0, 1] == -s.shortest_path_cost / s.battery_capacity      # the empty plan flies straight home
    assert r["front"][:, 0].max() > 0.9                                             # nearly all the data, on some plan
    planner = evaluate_planner(world, placements=2)
    naive = evaluate_naive(world, placements=2)
    for point in naive.front():
        assert (planner.front() >= point - 1e-9).all(axis=1).any()
    assert hypervolume(planner.front()) > hypervolume(naive.front())
    assert planner.metrics["seconds_per_placement"] < 20
