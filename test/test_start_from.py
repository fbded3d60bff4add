"""A run started from a policy's actor (``start_from``): it flies that actor from its first step, holds it (and α)
while the critics learn its values (``critic_warmup_updates``), then trains it; a checkpoint of other networks is
refused in one line naming the key; the command line resolves the file beside the config."""

import re
from pathlib import Path

import pytest
import torch

from uav_morl.cli import main
from uav_morl.drivers.training import trainer_for
from uav_morl.learn.config import ConfigError
from uav_morl.sim.family import Family

ROOT = Path(__file__).resolve().parent.parent
FAMILY = ROOT / "params" / "family.yaml"
pytestmark = pytest.mark.learning


@pytest.fixture(scope="module")
def family():
    return Family.load(FAMILY)


FAMILY_RUN = {"family": str(FAMILY), "encoder": "pooled", "num_envs": 4, "actor_average": 0.01}
"""What the tiny config changes for a run over the family with an averaged actor."""


def family_config(tiny_config, **overrides):
    return tiny_config(**{**FAMILY_RUN, **overrides})


@pytest.fixture(scope="module")
def source(tmp_path_factory, scenario, family):
    """A tiny family run's policy.pt: an averaged actor and its online actor, which differ."""
    from conftest import TINY
    from uav_morl.learn.config import TrainConfig
    out = tmp_path_factory.mktemp("source")
    cfg = TrainConfig(**{**TINY, **FAMILY_RUN, "total_steps": 200})
    trainer_for(cfg, scenario, out, resume=False, family=family).run(show_progress=False)
    return out / "policy.pt"


def tensors(module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def behaviour_steps(trainer) -> list[int]:
    """The steps at which the trainer's actor chose the behaviour (evaluation's deployed calls not counted)."""
    steps, act = [], trainer.agent.act

    def counted(*args, **kwargs):
        if not kwargs.get("deployed"):
            steps.append(trainer.progress.step)
        return act(*args, **kwargs)
    trainer.agent.act = counted
    return steps


def same(a, b) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a, b, strict=True))


def test_a_run_starts_from_the_actor_and_holds_it_while_the_critics_warm_up(tmp_path, tiny_config, scenario, family,
                                                                         source):
    payload = torch.load(source, weights_only=True)
    assert not same(payload["actor"].values(), payload["online_actor"].values())
    cfg = family_config(tiny_config, start_from="policy.pt", critic_warmup_updates=10_000, total_steps=300)
    trainer = trainer_for(cfg, scenario, tmp_path, resume=False, family=family, start_from=source)
    assert same(tensors(trainer.agent.actor), payload["online_actor"].values())
    assert same(tensors(trainer.agent.average_actor), payload["actor"].values())
    acted = behaviour_steps(trainer)
    actor, average, critic = tensors(trainer.agent.actor), tensors(trainer.agent.average_actor), \
        tensors(trainer.agent.critic)
    alpha = trainer.agent.alpha
    trainer.run(show_progress=False)
    assert acted and acted[0] == 0                       # the loaded actor flew the warm-up (it is 100 steps)
    assert trainer.progress.updates > 0
    assert same(tensors(trainer.agent.actor), actor) and same(tensors(trainer.agent.average_actor), average)
    assert trainer.agent.alpha == alpha
    assert not same(tensors(trainer.agent.critic), critic)


def test_past_the_critics_warm_up_the_actor_trains(tmp_path, tiny_config, scenario, family, source):
    cfg = family_config(tiny_config, start_from="policy.pt", critic_warmup_updates=20, total_steps=300)
    trainer = trainer_for(cfg, scenario, tmp_path, resume=False, family=family, start_from=source)
    actor = tensors(trainer.agent.actor)
    trainer.run(show_progress=False)
    assert trainer.progress.updates > 20
    assert not same(tensors(trainer.agent.actor), actor)


def test_without_start_from_the_warm_up_is_random(tmp_path, tiny_config, scenario, family):
    trainer = trainer_for(family_config(tiny_config, total_steps=100), scenario, tmp_path, resume=False,
                          family=family)
    acted = behaviour_steps(trainer)
    trainer.run(show_progress=False)
    assert trainer.progress.step == 100 and not acted


@pytest.mark.parametrize("change, fragment", [
    ({"hidden": [8]}, "its actor has hidden [16], this config [8]"),
    ({"encoder": "set"}, "its actor has encoder 'pooled', this config 'set'")])
def test_a_checkpoint_of_other_networks_is_refused_naming_the_key(tmp_path, tiny_config, scenario, family, source,
                                                                  change, fragment):
    cfg = family_config(tiny_config, start_from="policy.pt", **change)
    pattern = f"^training parameter 'start_from' = .*policy.pt.*: {re.escape(fragment)}$"
    with pytest.raises(ConfigError, match=pattern):
        trainer_for(cfg, scenario, tmp_path, resume=False, family=family, start_from=source)


def test_the_command_line_resolves_start_from_beside_the_config_and_refuses_a_bad_config_in_one_line(
        tmp_path, capsys, source):
    (tmp_path / "start.pt").write_bytes(source.read_bytes())
    config = tmp_path / "train.yaml"
    config.write_text("mosac_trainer:\n  ros__parameters:\n"
                      f"    scenario: {ROOT / 'params' / 'scenario.yaml'}\n    family: {FAMILY}\n"
                      "    encoder: pooled\n    hidden: [8]\n    start_from: start.pt\n")
    assert main(["train", "--config", str(config), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "'start_from' = 'start.pt'" in err and "its actor has hidden [16], this config [8]" in err
    assert not (tmp_path / "run").exists()
    config.write_text(config.read_text().replace("start.pt", "missing.pt"))
    assert main(["train", "--config", str(config), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'start_from' = 'missing.pt': no file at" in err, err
    config.write_text("mosac_trainer:\n  ros__parameters:\n    gamma: 3\n")
    assert main(["train", "--config", str(config), "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert err == "uav-morl train: training parameter 'gamma' must be a number in [0, 1], got 3\n", err
    assert not (tmp_path / "bad").exists()


def test_a_resumed_run_goes_on_from_its_own_state_not_from_the_checkpoint(tmp_path, tiny_config, scenario, family,
                                                                          source):
    cfg = family_config(tiny_config, start_from="policy.pt", critic_warmup_updates=20, total_steps=200)
    first = trainer_for(cfg, scenario, tmp_path, resume=False, family=family, start_from=source)
    first.run(show_progress=False)
    trained = tensors(first.agent.actor)
    assert not same(trained, torch.load(source, weights_only=True)["online_actor"].values())
    longer = family_config(tiny_config, start_from="policy.pt", critic_warmup_updates=20, total_steps=300)
    resumed = trainer_for(longer, scenario, tmp_path, family=family, start_from=tmp_path / "no-such-file.pt")
    assert resumed.progress.step == 200 and same(tensors(resumed.agent.actor), trained)
