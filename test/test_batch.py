"""The batched simulator equals N single environments with the same seeds, auto-reset included."""

import numpy as np
import pytest

from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.env import HarvestEnv


def test_batched_equals_single_with_autoreset(world):
    n, steps = 5, 400   # several episodes per scenario
    batch = HarvestBatch(n, world=world)
    obs, info = batch.reset(seed=100)
    singles = [HarvestEnv(world=world) for _ in range(n)]
    single_obs = [env.reset(seed=100 + e) for e, env in enumerate(singles)]
    assert np.array_equal(obs, np.stack([o for o, _ in single_obs]))
    masks = [i["action_mask"] for _, i in single_obs]
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(steps):
        actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        obs, reward, terminated, truncated, info = batch.step(actions)
        for e, env in enumerate(singles):
            o, r, term, trunc, i = env.step(int(actions[e]))
            assert np.array_equal(info["final_obs"][e], o)
            assert np.array_equal(reward[e], r)
            assert terminated[e] == term and truncated[e] == trunc
            assert info["collected"][e] == i["collected"] and info["granted"][e] == i["granted"]
            if term or trunc:
                episodes += 1
                row = list(info["episode_done"]).index(e)
                assert info["episode"][row, 0] == pytest.approx(i["episode"]["data"])
                assert info["episode"][row, 1] == i["episode"]["battery_used"]
                o, i = env.reset()
            assert np.array_equal(obs[e], o)
            assert np.array_equal(info["action_mask"][e], i["action_mask"])
            masks[e] = i["action_mask"]
    assert episodes >= 2 * n


def test_bad_arguments(world):
    with pytest.raises(ValueError, match="num_envs must be a positive integer, got 0"):
        HarvestBatch(0, world=world)
    batch = HarvestBatch(3, world=world)
    with pytest.raises(ValueError, match="seed list has 2 entries for num_envs = 3"):
        batch.reset(seed=[1, 2])
    batch.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match=r"actions must have shape \(3,\)"):
        batch.step(np.zeros(4))


def test_exploring_starts_are_feasible_states_and_missions_still_arrive(scenario):
    batch = HarvestBatch(16, exploring_starts=1.0)
    obs, info = batch.reset(seed=5)
    st = batch.state
    fi, fj = scenario.destination_index
    b_sc = scenario.move_cost * (np.abs(st.position[:, 0] - fi) + np.abs(st.position[:, 1] - fj))
    assert batch.exploring.all()
    assert (st.battery >= b_sc).all() and (st.battery <= scenario.battery_capacity).all()
    assert np.allclose(st.battery * 2, np.round(st.battery * 2))                 # on the 0.5-unit grid
    assert len({tuple(p) for p in st.position}) > 8                               # spread over the lattice
    assert (st.remaining < scenario.initial_data).any() and (st.remaining == scenario.initial_data).any()
    assert info["action_mask"].any(axis=1).all()
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(400):
        scores = rng.random(batch.mask.shape) * batch.mask
        _, _, term, trunc, info = batch.step(scores.argmax(axis=1))
        assert not trunc.any()
        if "episode_done" in info:
            ended += len(info["episode_done"])
            assert info["episode_exploring"].all()
    assert ended >= 16


def test_exploring_starts_mix_in_at_the_configured_rate():
    batch = HarvestBatch(400, exploring_starts=0.25)
    batch.reset(seed=11)
    assert 0.15 < batch.exploring.mean() < 0.35
