"""The harvest environment against DESIGN.md §2: conservation, battery, masks, scheduler, seeding, API."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from uav_morl.sim.channel import ChannelParams, rate
from uav_morl.sim.env import HarvestEnv
from uav_morl.sim.observation import observation_names, observation_size
from uav_morl.sim.uav import DX, DY, HOVER, NUM_ACTIONS


@pytest.fixture(scope="module")
def env(world):
    return HarvestEnv(world=world)


def random_valid(rng, mask):
    return int(rng.choice(np.flatnonzero(mask)))


def expected_mask(s, i, j, battery):
    """The valid actions by brute force: inside the area, and the shortest route still affordable."""
    fi, fj = s.destination_index
    ni, nj = s.lattice_shape
    out = np.zeros(NUM_ACTIONS, np.uint8)
    for a in range(NUM_ACTIONS):
        ti, tj = i + DX[a], j + DY[a]
        cost = s.hover_cost if a == HOVER else s.move_cost
        route = s.move_cost * (abs(ti - fi) + abs(tj - fj))
        out[a] = 0 <= ti < ni and 0 <= tj < nj and battery - cost >= route
    return out


@pytest.mark.filterwarnings("ignore:.*reward returned by `step\\(\\)` must be a float")
def test_registered_and_checked():
    env = gym.make("uav_morl/Harvest-v0")
    assert env.unwrapped.reward_space.shape == (2,)
    check_env(env.unwrapped, skip_render_check=True)


def test_spaces_and_layout(env, scenario):
    obs, info = env.reset(seed=0)
    k = scenario.num_devices
    assert obs.shape == (4 + 6 * k,) == (observation_size(k),) and obs.dtype == np.float32
    assert len(observation_names(k)) == obs.size
    assert env.observation_space.contains(obs)
    assert info["action_mask"].dtype == np.uint8 and info["action_mask"].shape == (5,)
    assert np.all(np.abs(obs) < 3)   # normalised to O(1)
    assert obs[1] == 1.0 and obs[0] == pytest.approx(32 / 100)


@pytest.mark.parametrize("seed", range(8))
def test_one_episode_accounting(env, scenario, seed):
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    params = ChannelParams.from_scenario(scenario)
    battery = scenario.battery_capacity
    collected_total = 0.0
    returns = np.zeros(2)
    done = False
    while not done:
        mask = info["action_mask"]
        i, j = (round(v / scenario.step_length) for v in env.uav_xy)
        assert np.array_equal(mask, expected_mask(scenario, i, j, env.battery)), "mask != infeasible set"
        snr, left = env.snr_db(), env.remaining_data()
        action = random_valid(rng, mask)
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        # scheduler: the highest SNR above threshold among devices with data, at most one (eq. 7-8)
        eligible = np.flatnonzero((snr >= scenario.snr_threshold_db) & (left > 0))
        if len(eligible):
            k = eligible[np.argmax(snr[eligible])]
            assert info["granted"] == k
            assert info["collected"] == pytest.approx(min(rate(snr[k], params), left[k]))
        else:
            assert info["granted"] == -1 and info["collected"] == 0.0
        changed = np.flatnonzero(env.remaining_data() != left)
        assert len(changed) <= 1
        # battery per eq. (3)
        cost = scenario.hover_cost if action == HOVER else scenario.move_cost
        battery -= cost
        assert env.battery == battery and info["energy"] == cost and not info["refused"]
        # data conservation and normalised reward
        collected_total += info["collected"]
        assert collected_total + env.remaining_data().sum() == pytest.approx(scenario.total_data, rel=1e-12)
        assert reward[0] == pytest.approx(info["collected"] / scenario.total_data)
        assert reward[1] == pytest.approx(-cost / scenario.battery_capacity)
        returns += reward
    assert terminated and not truncated and env.uav_xy == scenario.destination
    assert env.battery >= 0
    assert info["episode"]["data"] == pytest.approx(collected_total)
    assert np.allclose(info["episode"]["return"], returns, atol=1e-5)
    with pytest.raises(RuntimeError, match="after the episode ended"):
        env.step(0)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), choices=st.lists(st.integers(0, 4), min_size=0, max_size=250))
def test_any_valid_sequence_arrives(world, seed, choices):
    """Whatever the valid actions chosen (the list picks among them, then the choice repeats), the UAV
    arrives at p_F within the step cap with a non-negative battery."""
    env = HarvestEnv(world=world)
    obs, info = env.reset(seed=seed)
    n = 0
    terminated = truncated = False
    while not (terminated or truncated):
        valid = np.flatnonzero(info["action_mask"])
        assert len(valid) >= 1
        pick = choices[n] if n < len(choices) else (choices[-1] if choices else 0)
        obs, _, terminated, truncated, info = env.step(int(valid[pick % len(valid)]))
        n += 1
    assert terminated and not truncated
    assert env.uav_xy == world.scenario.destination and env.battery >= 0


def test_hover_forever_still_arrives(env, scenario):
    _, info = env.reset(seed=3)
    steps, done = 0, False
    while not done:
        action = HOVER if info["action_mask"][HOVER] else int(np.flatnonzero(info["action_mask"])[0])
        _, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        steps += 1
    assert terminated
    # 32 moves and (100 - 32) / 0.5 = 136 hovers: the longest feasible mission
    assert steps == 32 + 136 and env.battery == 0.0


def test_masked_action_is_refused_and_hovers(env, scenario):
    _, info = env.reset(seed=1)
    # at the start, fly west until the margin forbids it
    while info["action_mask"][2]:
        _, _, _, _, info = env.step(2)
    x, y = env.uav_xy
    battery = env.battery
    _, _, _, _, info = env.step(2)
    assert info["refused"] and env.uav_xy == (x, y) and env.battery == battery - scenario.hover_cost
    assert env.step(99)[4]["refused"]


def test_seed_determinism(env):
    def rollout(seed):
        rng = np.random.default_rng(7)
        obs, info = env.reset(seed=seed)
        trace = [obs]
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(random_valid(rng, info["action_mask"]))
            trace += [obs, r]
            done = term or trunc
        return np.concatenate([np.ravel(t) for t in trace]), env.device_positions()

    a, pa = rollout(5)
    b, pb = rollout(5)
    c, pc = rollout(6)
    assert np.array_equal(a, b) and np.array_equal(pa, pb)
    assert not np.array_equal(pa, pc)


def test_devices_on_distinct_free_cells(env, world):
    for seed in range(50):
        env.reset(seed=seed)
        xy = env.device_positions()
        cells = np.floor(xy / 5.0).astype(int)
        assert np.all(world.city.heights[cells[:, 0], cells[:, 1]] == 0)
        assert len({tuple(c) for c in cells}) == len(cells)


def test_explicit_placement(env):
    devices = [(102.5, 202.5), (302.5, 402.5), (502.5, 602.5), (2.5, 2.5), (597.5, 797.5), (302.5, 2.5)]
    env.reset(seed=0, options={"devices": devices})
    assert np.array_equal(env.device_positions(), np.array(devices))
    ix, iy = np.argwhere(env.world.city.heights > 0)[0]
    with pytest.raises(ValueError, match="not on a free cell"):
        env.reset(options={"devices": [(ix * 5 + 1.0, iy * 5 + 1.0)] + devices[1:]})
    with pytest.raises(ValueError, match="holds 5 devices, the scenario has num_devices = 6"):
        env.reset(options={"devices": devices[:5]})


def test_pickle_and_render(env):
    env.reset(seed=2)
    clone = pickle.loads(pickle.dumps(env))
    assert np.array_equal(clone.device_positions(), env.device_positions())
    a = env.step(0)
    b = clone.step(0)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    rendering = HarvestEnv(world=env.world, render_mode="rgb_array")
    rendering.reset(seed=0)
    frame = rendering.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0
