"""Planned tours (the guided missions' planner): the model's ranking, the flown shortlist, the closed-loop rule, and
the demonstrator that flies them in the trainer's guided missions."""

import itertools
from pathlib import Path

import numpy as np
import pytest

from uav_morl.references.demonstrator import NAIVE_RANDOM, PlannedTours
from uav_morl.references.naive import NaivePolicy
from uav_morl.references.plans import PlanFollower, plans, serving_cells
from uav_morl.references.tour import best_tour, fly_from, rank_subsets, rank_tours
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.env import HarvestEnv

ROOT = Path(__file__).resolve().parent.parent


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


def model_cost(world, row, points, tour):
    """A tour's data, battery and slots in the closed-form model (route and hover slots at the mean rate), by hand."""
    from uav_morl.references.tour import upload_slots
    s = world.scenario
    stops = [tuple(row["position"])] + [tuple(points[d]) for d in tour] + [tuple(s.destination_index)]
    steps = sum(abs(a[0] - b[0]) + abs(a[1] - b[1]) for a, b in zip(stops, stops[1:]))
    slots = upload_slots(world, row["device_cell"], row["device_xy"], row["remaining"], points)
    hover = sum(slots[d] for d in tour)
    return sum(row["remaining"][d] for d in tour), s.move_cost * steps + s.hover_cost * hover, steps + hover


def model_score(world, row, points, w, tour):
    s = world.scenario
    data, spent, _ = model_cost(world, row, points, tour)
    return w[0] * data / s.total_data - w[1] * spent / s.battery_capacity


@pytest.mark.parametrize("seed", [2_000_003, 2_000_007, 2_000_011])
def test_subsets_ranked_by_held_karp_give_the_best_score_of_every_order(world, seed):
    """At K = 6 every ordered subset can be scored: the best tour by subsets (each its shortest order) scores as
    the best of all 1 957, at each end and in between, with the battery tight or loose, devices emptied or not."""
    _, _, _, row = mission_start(world, seed)
    points = serving_cells(world, row["device_cell"])
    everything = plans(world.scenario.num_devices)
    for w, battery, emptied in [((1.0, 0.0), 10_000.0, []), ((1.0, 0.0), 60.0, []), ((0.7, 0.3), 100.0, [2]),
                                ((0.3, 0.7), 100.0, []), ((0.0, 1.0), 100.0, [0, 5])]:
        row = {**row, "remaining": row["remaining"].copy()}
        row["remaining"][emptied] = 0.0
        model = (world, row["position"], battery, row["remaining"], row["device_cell"], row["device_xy"], w,
                 points, 0, 0.0)
        by_order = [everything[t] for t in rank_tours(*model)]
        by_subset = rank_subsets(*model, count=10_000)
        assert model_score(world, row, points, w, by_subset[0]) == pytest.approx(
            model_score(world, row, points, w, by_order[0]), abs=1e-12), (w, battery)
        assert len({frozenset(t) for t in by_subset}) == len(by_subset) == len({frozenset(t) for t in by_order})
        assert not set(emptied) & {d for t in by_subset for d in t}


def test_a_tour_at_sixteen_devices_is_ranked_and_flown(world):
    """K = 16, past what enumeration reaches: the best tour by subsets fits the battery and the slots, and no
    tour of 2 000 drawn (random subsets, each in a nearest-neighbour and a random order) that fits scores more;
    best_tour flies a shortlist of them and returns distinct devices with data."""
    from uav_morl.references.tour import upload_slots
    s16 = world.scenario.replace(num_devices=16, battery_capacity=150.0)
    world16 = world.under(s16)
    _, _, _, row = mission_start(world16, 2_000_004)
    points = serving_cells(world16, row["device_cell"])
    slots = upload_slots(world16, row["device_cell"], row["device_xy"], row["remaining"], points)
    reachable = np.flatnonzero(np.isfinite(slots))
    rng = np.random.default_rng(0)
    drawn = []
    for _ in range(1_000):
        subset = list(rng.choice(reachable, size=int(rng.integers(1, len(reachable) + 1)), replace=False))
        drawn.append(list(rng.permutation(subset)))
        here, order, left = tuple(row["position"]), [], set(subset)
        while left:                                                  # nearest neighbour, by hand
            nxt = min(sorted(left), key=lambda d: abs(points[d][0] - here[0]) + abs(points[d][1] - here[1]))
            order.append(nxt), left.remove(nxt)
            here = tuple(points[nxt])
        drawn.append(order)
    for w in [(1.0, 0.0), (0.6, 0.4)]:
        first = rank_subsets(world16, row["position"], 150.0, row["remaining"], row["device_cell"],
                             row["device_xy"], w, points, count=1)[0]
        _, spent, slots_used = model_cost(world16, row, points, first)
        assert spent <= 150.0 + 1e-9 and slots_used <= s16.max_steps and len(first) >= 1
        fits = [t for t in drawn if model_cost(world16, row, points, t)[1] <= 150.0 + 1e-9
                and model_cost(world16, row, points, t)[2] <= s16.max_steps]
        assert fits and max(model_score(world16, row, points, w, t) for t in fits) <= \
            model_score(world16, row, points, w, first) + 1e-12, w
    tour = best_tour(world16, row, (1.0, 0.0), points, shortlist=4)
    assert tour and len(set(tour)) == len(tour) and set(tour) <= set(reachable.tolist())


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
    demonstrator = PlannedTours(world, 4, planned=0.5)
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
            copy = PlannedTours(world, 4, planned=0.5)
            copy.load_state(demonstrator.state())
            assert copy.state() == demonstrator.state()
        actions, toured, chance = demonstrator.act(rows, obs, mask, batch.state, preference)
        assert (toured == (rows & demonstrator.toured)).all()
        assert np.allclose(chance, np.where(demonstrator.toured, 0.0, NAIVE_RANDOM))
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


def test_a_familys_demonstrator_flies_each_mission_as_planned_in_its_own_scenario(world):
    """Over a family (K 1–16, batteries, starts, destinations, cities), each planned mission's tour is the best
    tour planned in its own scenario's world, past K = 7 included, and flown in the padded batch it gives the data
    and battery predicted by flying it alone in that scenario; Naive missions fly their K's rule. The state restores
    every row mid-mission: the copy acts as the original."""
    from uav_morl.references.demonstrator import FamilyTours
    from uav_morl.sim.family import Family
    from uav_morl.sim.world import world_for
    family = Family.load(ROOT / "params" / "family.yaml")
    n = 8
    batch = HarvestBatch(n, family=family)
    obs, info = batch.reset(seed=2_000_100)
    mask = info["action_mask"]
    demonstrator = FamilyTours(family, n, planned=0.75)
    rng = np.random.default_rng(3)
    missions = list(batch.missions)
    for e in range(n):
        demonstrator.start(e, rng, missions[e])
    planned = [e for e in range(n) if demonstrator.tours[e] is not None]
    assert planned and len(planned) < n and max(missions[e].num_devices for e in planned) > 7
    preference = np.tile(np.array([[1.0, 0.0], [0.6, 0.4]], np.float32), (n // 2, 1))
    rows = np.ones(n, np.bool_)
    worlds = {e: world_for(family.scenario(missions[e])) for e in planned}     # built from scratch, not shared
    starts = {e: {name: getattr(batch.state, name)[e].copy() for name in HarvestBatch.STATE_FIELDS}
              for e in planned}
    results, running, copy = {}, np.ones(n, np.bool_), None
    for step in range(400):
        if step == 15:
            copy = FamilyTours(family, n, planned=0.75)
            copy.load_state(demonstrator.state())
            assert copy.state() == demonstrator.state()
        actions, toured, chance = demonstrator.act(rows & running, obs, mask, batch.state, preference)
        assert np.allclose(chance, [0.0 if t is not None else NAIVE_RANDOM for t in demonstrator.tours])
        assert mask[np.flatnonzero(running), actions[running]].all()
        assert set(np.flatnonzero(toured)) == {e for e in planned if running[e]}
        if copy is not None:
            again, _, _ = copy.act(rows & running, obs, mask, batch.state, preference)
            assert np.array_equal(again[running], actions[running])
        obs, _, _, _, info = batch.step(np.where(running, actions, 0))
        mask = info["action_mask"]
        for row, e in enumerate(info.get("episode_done", [])):
            if running[e]:
                results[e] = info["episode"][row][:2]
                running[e] = False
        if not running.any():
            break
    assert not running.any()
    for e in planned:
        k = missions[e].num_devices
        own = {name: (value[..., :k] if name == "shadowing" else value[:k] if np.ndim(value) and
                      name not in ("position",) else value) for name, value in starts[e].items()}
        points = serving_cells(worlds[e], own["device_cell"])
        tour = best_tour(worlds[e], own, preference[e], points)
        assert demonstrator.tours[e].plan(0) == tour and all(0 <= d < k for d in tour)
        assert np.allclose(fly_from(worlds[e], own, [tuple(tour)], points)[0], results[e]), (e, missions[e])
