"""The batched simulator equals N single environments with the same seeds, auto-reset included."""

from pathlib import Path

import numpy as np
import pytest

from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.env import HarvestEnv

ROOT = Path(__file__).resolve().parent.parent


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


def test_a_family_batch_row_flies_as_a_single_environment_of_the_scenario_it_drew():
    from gymnasium.utils import seeding

    from uav_morl.sim.family import Family

    family = Family.load(ROOT / "params" / "family.yaml")
    n, seed = 4, 300
    batch = HarvestBatch(n, family=family)
    obs, info = batch.reset(seed=seed)
    k_max = family.num_devices[1]
    assert obs.shape == (n, 4 + 6 * k_max)
    mirrors = [seeding.np_random(seed + e)[0] for e in range(n)]

    def single(e):                         # the row's next mission, drawn from the same generator
        scenario = family.sample(mirrors[e])
        env = HarvestEnv(world=batch.cities[family.city_files.index(scenario.city_file)].under(scenario))
        env._np_random = mirrors[e]
        o, i = env.reset()
        return env, o, i

    envs, first = zip(*[(env, (o, i)) for env, o, i in map(single, range(n))])
    envs = list(envs)

    def same_obs(e, batched, o):
        k = envs[e].scenario.num_devices
        return np.array_equal(batched[:4 + 6 * k], o) and not batched[4 + 6 * k:].any()

    assert all(same_obs(e, obs[e], first[e][0]) for e in range(n))
    masks = [i["action_mask"] for _, i in first]
    rng = np.random.default_rng(1)
    seen = set()
    for _ in range(600):
        actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        obs, reward, terminated, truncated, info = batch.step(actions)
        for e in range(n):
            o, r, term, trunc, i = envs[e].step(int(actions[e]))
            assert same_obs(e, info["final_obs"][e], o) and np.array_equal(reward[e], r)
            assert terminated[e] == term and truncated[e] == trunc
            assert info["collected"][e] == i["collected"] and info["granted"][e] == i["granted"]
            seen.add((envs[e].scenario.num_devices, envs[e].scenario.city_file))
            if term or trunc:
                envs[e], o, i = single(e)
            assert same_obs(e, obs[e], o) and info["devices"][e] == envs[e].scenario.num_devices
            assert np.array_equal(info["action_mask"][e], i["action_mask"])
            masks[e] = i["action_mask"]
    assert len({k for k, _ in seen}) >= 5 and len({c for _, c in seen}) >= 3      # mixed K, mixed cities


def test_a_family_batch_resumed_from_its_state_flies_on_as_the_uninterrupted_one():
    from uav_morl.sim.family import Family

    family = Family.load(ROOT / "params" / "family.yaml")
    a, b = HarvestBatch(6, family=family), HarvestBatch(6, family=family)
    a.reset(seed=9)
    b.reset(seed=1)
    rng = np.random.default_rng(2)

    def steps(batch, n):
        out = []
        for _ in range(n):
            mask = batch.mask
            out.append(batch.step((rng.random(mask.shape) * mask).argmax(-1))[:2])
        return out

    steps(a, 150)
    b.load_state_dict(a.state_dict())
    state = rng.bit_generator.state
    ahead = steps(a, 150)
    rng.bit_generator.state = state
    assert all(np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1]) for x, y in zip(ahead, steps(b, 150)))
