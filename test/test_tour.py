"""Planned tours (the guided missions' planner): the model's ranking, the flown shortlist, the closed-loop rule, and
the demonstrator that flies them in the trainer's guided missions."""

import itertools

import numpy as np
import pytest

from uav_morl.references.demonstrator import NAIVE_RANDOM, PlannedTours
from uav_morl.references.naive import NaivePolicy
from uav_morl.references.plans import PlanFollower, plans, serving_cells
from uav_morl.references.tour import best_tour, fly_from, rank_tours
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.env import HarvestEnv


def mission_start(world, seed):
    env = HarvestEnv(world.scenario)
    obs, info = env.reset(seed=seed)
    row = {name: getattr(env._state, name)[0].copy() for name in HarvestBatch.STATE_FIELDS}
    return env, obs, info, row


class OneTour:
    """One plan on one observation at a time: a one-row PlanFollower."""

    def __init__(self, scenario, plan, points):
        self.follower = PlanFollower(scenario, 1)
        self.follower.assign(0, plan, points)

    def act(self, obs, mask):
        return int(self.follower.act(obs[None], np.asarray(mask)[None], np.ones(1, np.bool_))[0])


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
    data, battery = fly(env, obs, info, OneTour(s, tour, points))
    assert data == pytest.approx(predicted[0]) and battery == pytest.approx(predicted[1])
    env, obs, info, _ = mission_start(world, seed)
    naive_data, _ = fly(env, obs, info, NaivePolicy.for_scenario(s, s.num_devices))
    assert data >= naive_data


def test_the_demonstrator_plans_at_the_first_guided_slot_and_its_state_round_trips(world):
    """A planned mission's tour is planned when the mission is first flown guided (the best tour for its
    preference from the simulator's state), then followed; a Naive mission flies the rule for its N. The state
    restores every rule mid-mission: the copy acts as the original."""
    s = world.scenario
    batch = HarvestBatch(4, world=world)
    obs, info = batch.reset(seed=[2_000_003, 2_000_004, 2_000_005, 2_000_006])
    mask = info["action_mask"]
    demonstrator = PlannedTours(world, 4, planned=0.5, planned_random=0.3)
    rng = np.random.default_rng(1)
    for e in range(4):
        demonstrator.start(e, rng)
    assert demonstrator.toured.any() and not demonstrator.toured.all()      # both kinds among four missions
    assert (demonstrator.pending == demonstrator.toured).all()
    preference = np.array([[1.0, 0.0], [0.5, 0.5], [0.8, 0.2], [0.2, 0.8]], np.float32)
    rows = np.array([True, True, True, False])
    expected = {e: best_tour(world, {n: getattr(batch.state, n)[e] for n in HarvestBatch.STATE_FIELDS}, preference[e])
                for e in np.flatnonzero(demonstrator.toured & rows)}          # planned at the first slot it flies
    for step in range(40):
        if step == 1:
            assert {e: demonstrator.tours.plan(e) for e in expected} == expected
            assert not demonstrator.pending[list(expected)].any()
        if step == 20:
            copy = PlannedTours(world, 4, planned=0.5, planned_random=0.3)
            copy.load_state(demonstrator.state())
            assert copy.state() == demonstrator.state()
        actions, toured, chance = demonstrator.act(rows, obs, mask, batch.state, preference)
        assert (toured == (rows & demonstrator.toured)).all()
        assert np.allclose(chance, np.where(demonstrator.toured, 0.3, NAIVE_RANDOM))
        assert mask[np.flatnonzero(rows), actions[rows]].all()
        if step >= 20:
            again, _, _ = copy.act(rows, obs, mask, batch.state, preference)
            assert np.array_equal(again[rows], actions[rows])
        assert demonstrator.pending[3] == demonstrator.toured[3]            # never asked: never planned
        obs, _, _, _, info = batch.step(np.where(rows, actions, 0))
        mask = info["action_mask"]
    with pytest.raises(ValueError, match="a plan must be distinct device indices"):
        demonstrator.tours.assign(0, [0, 0], np.zeros((s.num_devices, 2), np.int64))


def test_the_follower_flies_each_row_as_if_alone(world):
    """Batched plans do not see each other: flying 6 plans side by side gives each plan's own actions."""
    s = world.scenario
    env, obs, info, row = mission_start(world, 2_000_007)
    points = serving_cells(world, row["device_cell"])
    chosen = [(), (0,), (3, 1), (5, 4, 2), (1, 0, 2, 3), tuple(range(s.num_devices))]
    together = PlanFollower.for_plans(s, chosen, points)
    batch = HarvestBatch(len(chosen), world=world)
    obs, info = batch.reset(seed=[2_000_007] * len(chosen))
    alone = [OneTour(s, plan, points) for plan in chosen]
    running = np.ones(len(chosen), np.bool_)
    for _ in range(60):
        actions = together.act(obs, info["action_mask"], running)
        assert [rule.act(obs[e], info["action_mask"][e]) for e, rule in enumerate(alone)] == actions.tolist()
        obs, _, _, _, info = batch.step(actions)
