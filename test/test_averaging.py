"""``uav-morl average``: one policy from a window of a run's snapshots, the uniform average of their actors."""

import numpy as np
import pytest
import torch

from uav_morl.cli import main
from uav_morl.learn import checkpoint
from uav_morl.drivers.averaging import average_snapshots, window
from uav_morl.learn.policy import MosacPolicy
from uav_morl.learn.trainer import Trainer, resume_or_start, snapshot_paths, snapshot_step

SMALL = dict(total_steps=300, warmup_steps=60, eval_every=100, checkpoint_every=100, actor_average=0.05)


@pytest.fixture(scope="module")
def run(tmp_path_factory, scenario, world, tiny_config):
    """A run with snapshots at 100, 200, 300, then extended to 400 (``--total-steps``) by a resume."""
    out = tmp_path_factory.mktemp("averaged") / "run"
    Trainer(tiny_config(**SMALL), scenario, out, world=world, snapshots=True).run(show_progress=False)
    resume_or_start(tiny_config(**dict(SMALL, total_steps=400)), scenario, out, snapshots=True,
                    world=world).run(show_progress=False)
    return out


def test_the_average_is_the_mean_of_the_window(run, scenario, world):
    paths = window(run, 200)
    assert [snapshot_step(p) for p in paths] == [200, 300, 400]        # the extension's snapshot included
    averaged = average_snapshots(paths)
    actors = [checkpoint.load(p)["actor"] for p in paths]
    for name, value in averaged["actor"].items():
        expected = torch.stack([a[name] for a in actors]).mean(dim=0)
        assert torch.allclose(value, expected, atol=1e-7)
        assert value.dtype == actors[0][name].dtype
    assert any(not torch.equal(actors[0][n], actors[-1][n]) for n in actors[0])    # a mean of different actors
    assert averaged["meta"]["averaged"] == {"snapshots": 3, "first_step": 200, "last_step": 400,
                                            "steps": [200, 300, 400]}
    one = average_snapshots(window(run, 300, 300))                    # a window of one is that snapshot
    for name, value in checkpoint.load(paths[1])["actor"].items():
        assert torch.equal(one["actor"][name], value)


def test_the_averaged_policy_loads_and_acts_like_any_policy(run, tmp_path, scenario, world, capsys):
    out = tmp_path / "averaged.pt"
    assert main(["average", str(run), "--from", "100", "--out", str(out)]) == 0
    assert "averaged 4 snapshots" in capsys.readouterr().out
    policy = MosacPolicy.load(out, scenario)                          # weights_only, checked against the scenario
    obs, info = world_batch(world)
    actions = policy.act_batch(obs, info["action_mask"], np.tile(np.float32([[0.5, 0.5]]), (len(obs), 1)))
    assert info["action_mask"][np.arange(len(obs)), actions].all()


def world_batch(world):
    from uav_morl.sim.batch import HarvestBatch
    return HarvestBatch(4, world=world).reset(seed=[1, 2, 3, 4])


def test_bad_windows_and_mixed_runs_are_refused(run, tmp_path, scenario, world, tiny_config, capsys):
    assert main(["average", str(run), "--from", "500", "--out", str(tmp_path / "x.pt")]) == 2
    assert "no snapshot between steps 500 and the end (its snapshots span 100–400)" in capsys.readouterr().err
    with pytest.raises(ValueError, match="last step 100 is before its first step 200"):
        window(run, 200, 100)
    with pytest.raises(ValueError, match="has no snapshots"):
        window(tmp_path, 0)
    other = tmp_path / "other"                     # another run: a different seed
    Trainer(tiny_config(**dict(SMALL, seed=1, total_steps=100)), scenario, other, world=world,
            snapshots=True).run(show_progress=False)
    with pytest.raises(ValueError, match="not a snapshot of the same run .*differs in: config, config.seed\\)"):
        average_snapshots([snapshot_paths(run)[0], snapshot_paths(other)[0]])
    assert not (tmp_path / "x.pt").exists()
