"""n-step returns from the replay buffer: the sums, the cut at a mission's end, the bootstrap state."""

import numpy as np
import pytest
import torch

from uav_morl.learn.replay import ReplayBuffer


def _fill(buffer: ReplayBuffer, steps: int, streams: int, ends_at: set[tuple[int, int]], terminal: set[tuple[int, int]]):
    """Row (t, e) holds obs = 100·t + e, reward (t + e, −1), next obs = −(100·t + e)."""
    for t in range(steps):
        obs = np.array([[100 * t + e] for e in range(streams)], np.float32)
        reward = np.array([[t + e, -1.0] for e in range(streams)], np.float32)
        term = np.array([(t, e) in terminal for e in range(streams)])
        ends = np.array([(t, e) in ends_at or (t, e) in terminal for e in range(streams)])
        mask = np.ones((streams, 5), bool)
        buffer.add(obs, np.full(streams, t % 5), reward, -obs, term, mask, mask, ends=ends)


def _expected(first_t: int, e: int, n: int, gamma: float, ends: set, terminal: set):
    reward, t = np.zeros(2), first_t
    for k in range(n):
        reward += gamma ** k * np.array([t + e, -1.0])
        if (t, e) in ends or (t, e) in terminal or k == n - 1:
            break
        t += 1
    not_done = 0.0 if (t, e) in terminal else gamma ** (t - first_t)
    return reward, -(100 * t + e), not_done


@pytest.mark.parametrize("capacity", [1000, 14])       # 14 rows: the buffer wraps, streams straddle the seam
def test_n_step_sample_sums_rewards_of_one_mission_and_bootstraps_after_them(capacity):
    streams, n, gamma = 2, 3, 0.5
    ends, terminal = {(4, 0)}, {(6, 1)}
    buffer = ReplayBuffer(capacity, 1, 5, 2, seed=3, n_step=n, gamma=gamma, streams=streams)
    _fill(buffer, 12, streams, ends, terminal)
    obs, action, reward, next_obs, not_done, mask, next_mask = buffer.sample(400)
    newest_allowed = 12 - n                             # the last n − 1 steps of each stream wait for successors
    seen = set()
    for i in range(400):
        t, e = divmod(int(obs[i, 0]), 100)
        assert t <= newest_allowed and (capacity > 100 or t >= 12 - capacity // streams)
        want_r, want_next, want_nd = _expected(t, e, n, gamma, ends, terminal)
        assert torch.allclose(reward[i], torch.tensor(want_r, dtype=torch.float32)), (t, e)
        assert next_obs[i, 0] == want_next and not_done[i] == pytest.approx(want_nd), (t, e)
        assert action[i] == t % 5
        seen.add((t, e))
    # every stream is sampled, and rows that end a mission (the cut) are among the draws
    assert {e for _, e in seen} == {0, 1}
    if capacity > 100:
        assert (4, 0) in seen or (3, 0) in seen


def test_n_step_sample_of_one_transition_missions_is_the_one_step_transition():
    """Every row ends its mission: an n-step sample is then exactly the stored one-step transition."""
    buffer = ReplayBuffer(100, 1, 5, 2, seed=7, n_step=4, gamma=0.9, streams=2)
    ends = {(t, e) for t in range(10) for e in range(2)}
    _fill(buffer, 10, 2, ends, {(5, 1)})
    obs, action, reward, next_obs, not_done, _, _ = buffer.sample(64)
    for i in range(64):
        t, e = divmod(int(obs[i, 0]), 100)
        assert reward[i].tolist() == [t + e, -1.0] and next_obs[i, 0] == -(100 * t + e)
        assert not_done[i] == (0.0 if (t, e) == (5, 1) else 1.0)


def test_n_step_needs_a_warm_up_longer_than_its_lag():
    from uav_morl.learn.config import ConfigError, TrainConfig
    with pytest.raises(ConfigError, match="'n_step' = 3 needs warmup_steps and buffer_size above .* = 32, got 16"):
        TrainConfig(n_step=3, num_envs=16, warmup_steps=16)


def test_n_step_add_refuses_a_batch_that_is_not_one_row_per_stream():
    buffer = ReplayBuffer(100, 1, 5, 2, n_step=3, streams=4)
    with pytest.raises(ValueError, match="one row per stream"):
        _fill(buffer, 1, 2, set(), set())
    with pytest.raises(ValueError, match="n_step"):
        ReplayBuffer(100, 1, 5, 2, n_step=0)
