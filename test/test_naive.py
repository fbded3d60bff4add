"""The Naive reference: N = 0 flies the shortest route, more targets collect more, every mission arrives."""

import numpy as np
import pytest

from uav_morl.references.naive import evaluate_naive
from uav_morl.references.naive import NaivePolicy
from uav_morl.sim.rollout import fly
from uav_morl.sim.env import HarvestEnv


@pytest.mark.parametrize("seed", [1_000_000, 1_000_001, 1_000_002])
def test_naive_family(world, scenario, seed):
    env = HarvestEnv(world=world)
    episodes = []
    for n in range(scenario.num_devices + 1):
        policy = NaivePolicy.for_scenario(scenario, n)
        episode = fly(env, lambda o, m: policy.act(o, m), seed=seed, reset=policy.reset)
        assert episode.arrived and episode.battery_used <= scenario.battery_capacity
        episodes.append(episode)
    assert episodes[0].battery_used == scenario.shortest_path_cost
    assert episodes[-1].data >= episodes[0].data
    assert episodes[-1].battery_used > episodes[0].battery_used


def test_naive_visits_its_target_first(world, scenario):
    env = HarvestEnv(world=world)
    policy = NaivePolicy.for_scenario(scenario, 1)
    obs, info = env.reset(seed=5)
    devices = env.device_positions()
    nearest = int(np.argmin(np.hypot(*(devices - np.array(scenario.start)).T)))
    while env.remaining_data()[nearest] > 0:
        obs, _, terminated, _, info = env.step(policy.act(obs, info["action_mask"]))
        assert not terminated, "arrived before emptying the nearest device"
    policy.act(obs, info["action_mask"])          # the policy sees the empty buffer at its next decision
    assert policy.done == [nearest] and policy.target is None


def test_naive_front_report(world):
    report = evaluate_naive(world, placements=3)
    assert report.returns.shape == (world.scenario.num_devices + 1, 2)
    assert np.all(report.arrived == 1.0)
    assert report.battery[0] == world.scenario.shortest_path_cost
    assert 0 < report.metrics["hypervolume"] < 1


def test_bad_target_count(scenario):
    with pytest.raises(ValueError, match="num_targets must lie in 0..6, got 7"):
        NaivePolicy.for_scenario(scenario, 7)
