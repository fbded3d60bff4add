"""The full-knowledge planner: plans flown leg by leg as the simulator flies them, a search that finds the front of
every plan where all plans can be flown, and a front that dominates Naive's, up to K = 16."""

import numpy as np
import pytest
from gymnasium.utils import seeding

from uav_morl.evaluation.metrics import hypervolume, non_dominated
from uav_morl.references.legs import ENDED, Episode, Legs, fly_legs
from uav_morl.references.naive import evaluate_naive
from uav_morl.references.planner import enumerated_front, evaluate_planner, placement_front
from uav_morl.references.plans import plans, serving_cells
from uav_morl.sim.channel import ChannelParams, path_gain_db, snr_db
from uav_morl.sim.serving import serving_lattice
from uav_morl.sim.world import world_for


def world_with(scenario, k):
    return world_for(scenario.replace(num_devices=k))


def episode_of(world, seed):
    rng, _ = seeding.np_random(seed)
    cells, shadowing = world.draw_episode(rng)
    return Episode.for_placement(world, cells, shadowing, serving_cells(world, cells))


def same_front(a, b):
    """Fronts equal up to the last bits of a sum (the same uploads added in another order)."""
    a, b = non_dominated(np.round(a, 9)), non_dominated(np.round(b, 9))
    return a.shape == b.shape and np.array_equal(a, b)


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


@pytest.mark.parametrize("seed", [1_000_003, 1_000_023])
def test_every_plan_flown_leg_by_leg_ends_as_the_batched_simulator_flies_it(scenario, seed):
    world = world_with(scenario, 5)
    everything = plans(5)
    flown = enumerated_front(world, seed)
    episode = episode_of(world, seed)
    states = Legs.start(world.scenario).take(np.zeros(len(everything), np.int64))
    over = np.zeros(len(everything), np.bool_)
    arrived = np.zeros(len(everything), np.bool_)
    for position in range(6):                                     # the plans' position-th legs, all at once
        targets = np.array([p[position] if position < len(p) else -1 for p in everything])
        rows = np.flatnonzero(~over & ((targets >= 0) | (np.array([len(p) for p in everything]) == position)))
        ends, outcome, reached = fly_legs(states, rows, targets[rows], episode, world.physics)
        for name, values in zip(Legs._fields, ends):
            getattr(states, name)[rows] = values
        over[rows] |= outcome == ENDED
        arrived[rows] |= reached
    assert over.all()
    assert np.array_equal(states.data, flown["data"])                          # bit for bit
    assert np.array_equal(world.scenario.battery_capacity - states.battery, flown["battery"])
    assert np.array_equal(arrived, flown["arrived"] > 0)


@pytest.mark.parametrize("k, seeds", [(3, [1_000_003, 1_000_011, 1_000_028]),
                                      (4, [1_000_004, 1_000_011, 1_000_022]),
                                      (5, [1_000_010, 1_000_013, 1_000_023]),
                                      (6, [1_000_004, 1_000_013, 1_000_061])])
def test_the_search_finds_the_front_of_every_plan(scenario, k, seeds):
    """On placements where flying the best modelled order per subset missed part of the front of all plans (and at
    K = 5, 6 one where a data slack of 0.1·D0 did)."""
    world = world_with(scenario, k)
    for seed in seeds:
        found, every = placement_front(world, seed), enumerated_front(world, seed)
        assert same_front(found["front"], every["front"]), seed
        assert abs(hypervolume(found["front"]) - hypervolume(every["front"])) < 1e-12


def test_the_plans_found_fly_closed_loop_as_the_search_flew_them(scenario):
    world = world_with(scenario, 8)
    r = placement_front(world, 1_000_002)
    searched = r["searched"]
    assert np.array_equal(r["data"], searched.data) and np.array_equal(r["battery"], searched.battery)
    assert same_front(r["returns"], r["front"]) and len(r["plans"]) == len(r["front"])   # flown: the front only
    assert all(len(set(p)) == len(p) for p in r["plans"])


def test_the_planner_front_dominates_naive_on_held_out_placements(world):
    s = world.scenario
    r = placement_front(world, 1_000_001)
    assert r["arrived"].all()
    assert r["battery"].min() == s.shortest_path_cost                           # the straight flight home
    assert r["front"][:, 0].max() > 0.9                                         # nearly all the data, on some plan
    planner = evaluate_planner(world, placements=2)
    naive = evaluate_naive(world, placements=2)
    for point in naive.front():
        assert (planner.front() >= point - 1e-9).all(axis=1).any()
    assert hypervolume(planner.front()) > hypervolume(naive.front())


def test_the_planner_answers_every_preference_at_least_as_well_as_every_naive_rule(scenario):
    """Per placement and w, the planner's answer scores at least what each of Naive's N rules scores for w. On
    this placement at K = 3 Naive's N = 3 empties all three devices with 61 battery units, the best plan of the
    family with 74: the reference takes the rule where it scores more."""
    from uav_morl.evaluation.metrics import preference_grid
    from uav_morl.references.naive import naive_results

    world, seed = world_with(scenario, 3), 3_000_000
    s, weights = world.scenario, preference_grid()
    plans_only = placement_front(world, seed)
    naive = naive_results(world, [seed])[:, 0]                                 # (K + 1, 4)
    assert naive[3, 1] < plans_only["battery"][plans_only["data"] >= s.total_data - 1e-6].min() - 5
    planner = evaluate_planner(world, placements=1, seed_base=seed, weights=weights)
    naive_returns = np.stack([naive[:, 0] / s.total_data, -naive[:, 1] / s.battery_capacity], axis=1)
    scores = (planner.returns * weights).sum(axis=1)
    assert (scores >= (naive_returns @ weights.T).max(axis=0) - 1e-12).all()
    assert (scores >= (plans_only["returns"] @ weights.T).max(axis=0) - 1e-12).all()


def test_the_planner_scales_to_sixteen_devices(scenario):
    world = world_with(scenario, 16)
    r = placement_front(world, 1_000_003)
    naive = evaluate_naive(world, placements=1, seed_base=1_000_003)
    assert r["arrived"].all() and len(r["front"]) > 16
    for point in naive.front():
        assert (r["front"] >= point - 1e-9).all(axis=1).any()
