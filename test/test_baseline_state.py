"""A morl-baselines learner's training state saved without pickle and loaded back (uav_morl.references.baseline_state),
and a baseline run resumed from it (uav_morl.references.baselines.train_baseline(resume_from=...))."""

import random

import pytest

pytest.importorskip("morl_baselines", reason="needs the baselines extra: pip install .[baselines]")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from uav_morl.references import baseline_state, baselines  # noqa: E402
from uav_morl.references.baselines import train_baseline  # noqa: E402
from uav_morl.sim.env import HarvestEnv  # noqa: E402


@pytest.fixture(autouse=True)
def one_torch_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def agent_of(name, world, seed=0):
    library = baselines._import_library()
    env = HarvestEnv(world=world)
    env.reset(seed=seed)
    return library["Envelope" if name == "envelope" else "GPILS"](env, log=False, seed=seed, device="cpu")


@pytest.mark.parametrize("name", baselines.ALGORITHMS)
def test_a_saved_state_loads_back_into_a_fresh_agent(tmp_path, world, name):
    agent = agent_of(name, world)
    env = agent.env
    obs, _ = env.reset(seed=3)
    for _ in range(150):                                        # fill part of the buffer, with priorities
        action = env.action_space.sample()
        next_obs, reward, terminated, truncated, _ = env.step(action)
        agent.replay_buffer.add(obs, action, reward, next_obs, terminated)
        obs = next_obs if not (terminated or truncated) else env.reset()[0]
    agent.replay_buffer.update_priorities(np.arange(0, 150, 7), np.linspace(0.5, 3.0, 22))
    agent.global_step, agent.num_episodes = 150, 4
    for net in baseline_state._networks(agent)["q"]:
        torch.nn.init.normal_(next(net.parameters()))
    random.random(), np.random.random(), torch.rand(1), agent.np_random.random()
    baseline_state.save(tmp_path / "state.pt", agent, {"steps": 150})
    expected = (random.random(), np.random.random(), float(torch.rand(1)), agent.np_random.random())

    fresh = agent_of(name, world, seed=1)
    assert baseline_state.load(tmp_path / "state.pt", fresh) == {"steps": 150}
    for role in ("q", "target"):
        for a, b in zip(baseline_state._networks(agent)[role], baseline_state._networks(fresh)[role]):
            for key, value in a.state_dict().items():
                assert torch.equal(value, b.state_dict()[key]), (role, key)
    saved, loaded = agent.replay_buffer, fresh.replay_buffer
    assert (loaded.size, loaded.ptr) == (saved.size, saved.ptr) == (150, 150)
    for field in ("obs", "next_obs", "actions", "rewards", "dones"):
        assert np.array_equal(getattr(loaded, field)[:150], getattr(saved, field)[:150]), field
    assert np.allclose(loaded.tree.nodes[-1], saved.tree.nodes[-1]) and np.isclose(loaded.tree.nodes[0][0],
                                                                                   saved.tree.nodes[0][0])
    assert (fresh.global_step, fresh.num_episodes) == (150, 4)
    assert (random.random(), np.random.random(), float(torch.rand(1)), fresh.np_random.random()) == expected


def test_a_state_of_another_learner_or_a_corrupt_file_is_refused(tmp_path, world):
    baseline_state.save(tmp_path / "envelope.pt", agent_of("envelope", world))
    with pytest.raises(baseline_state.BaselineStateError, match="baseline state of 'Envelope'.*into a GPILS"):
        baseline_state.load(tmp_path / "envelope.pt", agent_of("gpi-ls", world))
    (tmp_path / "corrupt.pt").write_bytes(b"\x80\x04not a state")
    with pytest.raises(baseline_state.BaselineStateError, match="corrupt.pt: not a readable baseline state"):
        baseline_state.load(tmp_path / "corrupt.pt", agent_of("envelope", world))


@pytest.mark.parametrize("name", baselines.ALGORITHMS)
def test_a_resumed_run_continues_its_steps_updates_rows_and_buffer(tmp_path, world, name):
    saved = []

    def keep_first(row, save, front):
        if not saved:
            save(tmp_path / "state.pt")
            saved.append(row)

    whole = train_baseline(name, world, 240, 5, 120, 1, tmp_path / "whole", log=lambda _: None, show_progress=False,
                           on_evaluation=keep_first)
    assert saved[0]["step"] == 120
    rows = train_baseline(name, world, 240, 5, 120, 1, tmp_path / "resumed", log=lambda _: None,
                          show_progress=False, resume_from=tmp_path / "state.pt")
    assert [r["step"] for r in rows] == [120, 240] and rows[0] == whole[0]
    assert rows[1]["updates"] == whole[1]["updates"] == 240 - 100 + 1      # one update a step from step 100
    assert rows[1]["wall_s"] > rows[0]["wall_s"]
    lines = (tmp_path / "resumed" / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 2                                  # the checkpoint's row once, then the new one
