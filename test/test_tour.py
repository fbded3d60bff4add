"""Planned tours (the guided missions' planner): the model's ranking, the flown shortlist, the closed-loop rule."""

import itertools

import numpy as np
import pytest

from uav_morl.references.naive import NaivePolicy
from uav_morl.references.plans import plans, serving_cells
from uav_morl.references.tour import TourPolicy, best_tour, fly_from, rank_tours
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.env import HarvestEnv


def mission_start(world, seed):
    env = HarvestEnv(world.scenario)
    obs, info = env.reset(seed=seed)
    row = {name: getattr(env._state, name)[0].copy() for name in HarvestBatch.STATE_FIELDS}
    return env, obs, info, row


def fly(env, obs, info, rule):
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(rule.act(obs, info["action_mask"]))
        done = terminated or truncated
    totals = env.episode_totals()
    return totals["data"], totals["battery_used"]


def test_the_model_ranks_the_shortest_route_first_at_the_data_end(world):
    s = world.scenario
    _, _, _, row = mission_start(world, 2_000_000)
    points = serving_cells(world, row["device_cell"])
    big = 10_000.0                                                   # a battery that pays for any tour
    ranked = rank_tours(world, row["position"], big, row["remaining"], row["device_cell"], row["device_xy"],
                        (1.0, 0.0), points)
    first = plans(s.num_devices)[ranked[0]]
    assert sorted(first) == list(range(s.num_devices))

    def route(order):                                                # Manhattan lattice steps, by hand
        stops = [tuple(row["position"])] + [tuple(points[d]) for d in order] + [tuple(s.destination_index)]
        return sum(abs(a[0] - b[0]) + abs(a[1] - b[1]) for a, b in zip(stops, stops[1:]))
    assert route(first) == min(route(p) for p in itertools.permutations(range(s.num_devices)))


def test_the_energy_end_flies_home_and_empty_devices_are_never_visited(world):
    env, obs, info, row = mission_start(world, 2_000_001)
    assert best_tour(world, row, (0.0, 1.0)) == []
    row["remaining"][[1, 4]] = 0.0
    tour = best_tour(world, row, (1.0, 0.0))
    assert tour and not {1, 4} & set(tour)
    with pytest.raises(ValueError, match="preference must be two non-negative weights"):
        rank_tours(world, row["position"], 100.0, row["remaining"], row["device_cell"], row["device_xy"],
                   (1.0, -0.5), serving_cells(world, row["device_cell"]))
    with pytest.raises(ValueError, match="shortlist must be a positive integer, got 0"):
        best_tour(world, row, (1.0, 0.0), shortlist=0)


@pytest.mark.parametrize("seed", [2_000_002, 2_000_005, 2_000_013])
def test_the_rule_flies_what_the_planner_predicted_and_beats_naive_at_the_data_end(world, seed):
    s = world.scenario
    env, obs, info, row = mission_start(world, seed)
    points = serving_cells(world, row["device_cell"])
    tour = best_tour(world, row, (1.0, 0.0), points)
    predicted = fly_from(world, row, [tuple(tour)], points)[0]
    data, battery = fly(env, obs, info, TourPolicy(s, tour, points))
    assert data == pytest.approx(predicted[0]) and battery == pytest.approx(predicted[1])
    env, obs, info, _ = mission_start(world, seed)
    naive_data, _ = fly(env, obs, info, NaivePolicy.for_scenario(s, s.num_devices))
    assert data >= naive_data


def test_tour_rule_state_round_trip_and_pending_rule(world):
    s = world.scenario
    env, obs, info, row = mission_start(world, 2_000_003)
    points = serving_cells(world, row["device_cell"])
    pending = TourPolicy(s)
    assert pending.pending and TourPolicy.from_state(s, pending.state()).pending
    with pytest.raises(RuntimeError, match="before plan"):
        pending.act(obs, info["action_mask"])
    with pytest.raises(ValueError, match="a plan must be distinct device indices"):
        TourPolicy(s, [0, 0], points)
    rule = TourPolicy(s, best_tour(world, row, (1.0, 0.0), points), points)
    for _ in range(25):
        obs, _, _, _, info = env.step(rule.act(obs, info["action_mask"]))
    copy = TourPolicy.from_state(s, rule.state())
    for _ in range(40):
        a, b = rule.act(obs, info["action_mask"]), copy.act(obs, info["action_mask"])
        assert a == b
        obs, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            break
