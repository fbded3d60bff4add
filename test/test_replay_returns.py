"""Returns-to-go in the replay buffer (self-imitation): set when a mission arrives, never for a cut or open one."""

import numpy as np
import pytest
import torch

from uav_morl.learn.replay import ReplayBuffer


def _add(buffer, rewards, terminated, ends):
    streams = len(rewards)
    z = np.zeros((streams, 1), np.float32)
    mask = np.ones((streams, 5), bool)
    buffer.add(z, np.zeros(streams, np.int64), np.array(rewards, np.float32), z, np.array(terminated), mask, mask,
               ends=np.array(ends))


def test_returns_are_written_when_a_mission_arrives():
    buffer = ReplayBuffer(20, 1, 5, 2, streams=2, gamma=0.5, returns=True)
    _add(buffer, [[1, -1], [0, 1]], [False, False], [False, False])
    assert not buffer.ret_valid[:2].any()                      # both missions are in flight
    _add(buffer, [[2, -1], [0, 1]], [False, False], [False, True])    # stream 1 cut by the cap: its tail is unknown
    _add(buffer, [[4, -1], [0, 3]], [True, False], [True, False])     # stream 0 arrives; stream 1 starts anew
    g = buffer.ret[[0, 2, 4]].tolist()
    assert g == [pytest.approx([1 + 0.5 * 2 + 0.25 * 4, -1 - 0.5 - 0.25]), pytest.approx([2 + 0.5 * 4, -1.5]),
                 pytest.approx([4, -1])]
    assert buffer.ret_valid.tolist()[:6] == [True, False, True, False, True, False]
    _add(buffer, [[0, 0], [0, 2]], [False, True], [False, True])      # stream 1's new mission arrives after 2 rows
    assert buffer.ret[[5, 7]].tolist() == [pytest.approx([0, 3 + 0.5 * 2]), pytest.approx([0, 2])]
    assert buffer.ret_valid[[1, 3]].tolist() == [False, False]


def test_sampled_returns_match_their_rows_and_overwritten_rows_lose_theirs():
    buffer = ReplayBuffer(6, 1, 5, 2, streams=2, gamma=1.0, returns=True)
    for t in range(3):
        _add(buffer, [[t, 0], [10 * t, 0]], [t == 2, t == 2], [t == 2, t == 2])
    assert buffer.ret[:, 0].tolist() == [3, 30, 3, 30, 2, 20] and buffer.ret_valid.all()
    _add(buffer, [[7, 0], [7, 0]], [False, False], [False, False])    # wraps onto rows 0 and 1
    assert buffer.ret_valid.tolist() == [False, False, True, True, True, True]
    sample = buffer.sample(64)
    ret, valid = sample.ret, sample.ret_valid
    assert ret.shape == (64, 2) and valid.shape == (64,)
    assert set(ret[valid, 0].tolist()) <= {3.0, 30.0, 2.0, 20.0}


def test_returns_survive_a_save_and_a_mission_in_flight_resumes():
    a = ReplayBuffer(50, 1, 5, 2, streams=2, gamma=0.9, returns=True, seed=3)
    b = ReplayBuffer(50, 1, 5, 2, streams=2, gamma=0.9, returns=True, seed=3)
    steps = [([[1, 0], [2, 0]], [False, False]), ([[1, 0], [2, 0]], [True, False]), ([[5, 0], [1, 0]], [False, True])]
    for rewards, term in steps[:2]:
        _add(a, rewards, term, term)
        _add(b, rewards, term, term)
    b2 = ReplayBuffer(50, 1, 5, 2, streams=2, gamma=0.9, returns=True, seed=3)
    b2.load_state_dict(b.state_dict())
    _add(a, *steps[2][:1], steps[2][1], steps[2][1])
    _add(b2, *steps[2][:1], steps[2][1], steps[2][1])
    assert torch.equal(a.ret, b2.ret) and torch.equal(a.ret_valid, b2.ret_valid)
    assert b2.ret[1, 0] == pytest.approx(2 + 0.9 * 2 + 0.81 * 1) and b2.ret_valid[1]   # stream 1's mission spans the save


def test_a_buffer_saved_without_returns_leaves_the_missions_in_flight_invalid():
    old = ReplayBuffer(50, 1, 5, 2, streams=2, gamma=1.0)
    _add(old, [[1, 0], [1, 0]], [False, False], [False, False])
    new = ReplayBuffer(50, 1, 5, 2, streams=2, gamma=1.0, returns=True)
    new.load_state_dict(old.state_dict())
    _add(new, [[1, 0], [1, 0]], [True, True], [True, True])
    assert not new.ret_valid.any()                             # their first rows' returns were never known
    _add(new, [[1, 0], [1, 0]], [True, True], [True, True])
    assert new.ret_valid[4:6].all()


def test_returns_need_one_row_per_stream():
    buffer = ReplayBuffer(50, 1, 5, 2, streams=2, returns=True)
    with pytest.raises(ValueError, match="one row per stream"):
        _add(buffer, [[1, 0]], [False], [False])


def test_a_mission_with_a_row_added_as_not_eligible_gets_no_returns_and_eligibility_survives_a_save():
    buffer = ReplayBuffer(20, 1, 5, 2, streams=2, gamma=1.0, returns=True)
    z, mask = np.zeros((2, 1), np.float32), np.ones((2, 5), bool)

    def add(buf, term, eligible):
        buf.add(z, np.zeros(2, np.int64), np.ones((2, 2), np.float32), z, np.array(term), mask, mask,
                eligible=np.array(eligible))
    add(buffer, [False, False], [True, True])
    add(buffer, [False, False], [True, False])           # stream 1's mission has a row that is not eligible
    saved = ReplayBuffer(20, 1, 5, 2, streams=2, gamma=1.0, returns=True)
    saved.load_state_dict(buffer.state_dict())
    for buf in (buffer, saved):
        add(buf, [True, True], [True, True])                 # both arrive
        assert buf.ret_valid[:6].tolist() == [True, False, True, False, True, False]
        assert buf.ret[[0, 2, 4], 0].tolist() == [3.0, 2.0, 1.0]
        add(buf, [True, True], [True, True])                 # a new mission of stream 1 is eligible again
        assert buf.ret_valid[6:8].tolist() == [True, True]
