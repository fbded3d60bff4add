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
    kind = {"envelope": "Envelope", "gpi-ls": "GPILS", "morld": "MORLD"}[name]
    extra = {"policy_name": "MOSACDiscrete"} if name == "morld" else {}
    return library[kind](env, log=False, seed=seed, device="cpu", **extra)


@pytest.mark.parametrize("name", baselines.ALGORITHMS)
def test_a_saved_state_loads_back_into_a_fresh_agent(tmp_path, world, name):
    agent = agent_of(name, world)
    env = agent.env
    buffers = baseline_state._buffers(agent)
    obs, _ = env.reset(seed=3)
    for step in range(150):                                     # fill part of the buffers
        action = env.action_space.sample()
        next_obs, reward, terminated, truncated, _ = env.step(action)
        buffers[step % len(buffers)].add(obs, action, reward, next_obs, terminated)
        obs = next_obs if not (terminated or truncated) else env.reset()[0]
    if hasattr(buffers[0], "tree"):                             # prioritised: priorities of their own
        buffers[0].update_priorities(np.arange(0, 150, 7), np.linspace(0.5, 3.0, 22))
    agent.global_step = 150
    for nets in baseline_state._networks(agent).values():
        for net in nets:
            torch.nn.init.normal_(next(net.parameters()))
    random.random(), np.random.random(), torch.rand(1), agent.np_random.random()
    baseline_state.save(tmp_path / "state.pt", agent, {"steps": 150})
    expected = (random.random(), np.random.random(), float(torch.rand(1)), agent.np_random.random())

    fresh = agent_of(name, world, seed=1)
    assert baseline_state.load(tmp_path / "state.pt", fresh) == {"steps": 150}
    for role, nets in baseline_state._networks(agent).items():
        for a, b in zip(nets, baseline_state._networks(fresh)[role], strict=True):
            for key, value in a.state_dict().items():
                assert torch.equal(value, b.state_dict()[key]), (role, key)
    for saved, loaded in zip(buffers, baseline_state._buffers(fresh), strict=True):
        assert (loaded.size, loaded.ptr) == (saved.size, saved.ptr) and saved.size > 0
        for field in ("obs", "next_obs", "actions", "rewards", "dones"):
            assert np.array_equal(getattr(loaded, field)[:saved.size], getattr(saved, field)[:saved.size]), field
        if hasattr(saved, "tree"):
            assert np.allclose(loaded.tree.nodes[-1], saved.tree.nodes[-1])
            assert np.isclose(loaded.tree.nodes[0][0], saved.tree.nodes[0][0])
    assert fresh.global_step == 150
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

    whole = train_baseline(name, world, 160, 5, 80, 1, tmp_path / "whole", log=lambda _: None, show_progress=False,
                           on_evaluation=keep_first)
    assert saved[0]["step"] == 80
    rows = train_baseline(name, world, 160, 5, 80, 1, tmp_path / "resumed", log=lambda _: None,
                          show_progress=False, resume_from=tmp_path / "state.pt")
    assert [r["step"] for r in rows] == [80, 160] and rows[0] == whole[0]
    # one update a step from step 100 (MORL/D: its members learn from step 20 000)
    assert rows[1]["updates"] == whole[1]["updates"] == (0 if name == "morld" else 160 - 100 + 1)
    assert rows[1]["wall_s"] > rows[0]["wall_s"]
    lines = (tmp_path / "resumed" / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 2                                  # the checkpoint's row once, then the new one
