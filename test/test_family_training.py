"""A run over a scenario family: missions of mixed K in one replay, a policy that loads for any member of the
family and refuses, in one line, a scenario outside it; the run resumes as it would have gone on."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from uav_morl.drivers.training import trainer_for
from uav_morl.learn.checkpoint import CheckpointMismatch
from uav_morl.learn.policy import MosacPolicy
from uav_morl.sim.family import Family
from uav_morl.sim.env import HarvestEnv

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.learning


@pytest.fixture(scope="module")
def family():
    return Family.load(ROOT / "params" / "family.yaml")


def family_run(tmp_path, tiny_config, scenario, family, **overrides):
    cfg = tiny_config(family=str(ROOT / "params" / "family.yaml"), encoder="pooled", num_envs=4, **overrides)
    return trainer_for(cfg, scenario, tmp_path, resume=False, family=family)


def test_a_family_run_learns_from_mixed_missions_and_its_policy_serves_any_member(tmp_path, tiny_config, scenario,
                                                                                 world, family):
    trainer = family_run(tmp_path, tiny_config, scenario, family, total_steps=400, eval_every=400)
    trainer.run(show_progress=False)
    stored = trainer.buffer.obs[:trainer.buffer.size].numpy()
    blocks = stored[:, 4:].reshape(len(stored), 16, 6)
    ks = (blocks[:, :, 2] > 0).sum(axis=1)
    assert stored.shape[1] == 4 + 6 * 16 and len(set(ks.tolist())) >= 3          # several K in one replay
    for k, battery in ((3, 80.0), (10, 120.0), (16, 150.0)):
        member = scenario.replace(num_devices=k, battery_capacity=battery)
        policy = MosacPolicy.load(tmp_path / "policy.pt", member)
        env = HarvestEnv(world=world.under(member))                              # the member's own missions
        for seed in (1_000_000, 1_000_001):
            obs, info = env.reset(seed=seed)
            assert obs.shape == (4 + 6 * k,)
            for w in ((1.0, 0.0), (0.0, 1.0)):
                assert info["action_mask"][policy.act(obs, info["action_mask"], w)] == 1       # a valid action
    with pytest.raises(CheckpointMismatch) as err:
        MosacPolicy.load(tmp_path / "policy.pt", scenario.replace(num_devices=17))
    assert str(err.value).endswith("scenario parameter 'num_devices' = 17 lies outside the family's range [1, 16]")
    with pytest.raises(CheckpointMismatch, match="'altitude' = 70.0 differs from the family's 60.0"):
        MosacPolicy.load(tmp_path / "policy.pt", scenario.replace(altitude=70.0))


@pytest.mark.parametrize("guided", [{}, {"guided_missions": 0.5, "guided_planned": 0.75}],
                         ids=["own missions", "guided by the family's demonstrator"])
def test_a_family_run_resumed_goes_on_as_the_uninterrupted_one(tmp_path, tiny_config, scenario, family, guided):
    whole = family_run(tmp_path / "whole", tiny_config, scenario, family, total_steps=400, checkpoint_every=200,
                       **guided)
    whole.run(show_progress=False)
    if guided:                                      # the demonstrator's planned tours flew some of the missions
        assert whole.demonstrator is not None
        assert any(saved.get("kind") == "tour" for saved in whole.demonstrator.state())
    half = family_run(tmp_path / "half", tiny_config, scenario, family, total_steps=200, checkpoint_every=200,
                      **guided)
    half.run(show_progress=False)
    cfg = tiny_config(family=str(ROOT / "params" / "family.yaml"), encoder="pooled", num_envs=4, total_steps=400,
                      checkpoint_every=200, **guided)
    resumed = trainer_for(cfg, scenario, tmp_path / "half", resume=True, family=family)
    assert resumed.progress.step == 200
    resumed.run(show_progress=False)
    if guided:
        assert resumed.demonstrator.state() == whole.demonstrator.state()
    assert np.array_equal(resumed.obs, whole.obs) and resumed.progress.updates == whole.progress.updates
    for a, b in zip(resumed.agent.actor.parameters(), whole.agent.actor.parameters()):
        assert np.array_equal(a.detach().numpy(), b.detach().numpy())


def test_a_run_goes_on_drawing_from_a_reweighted_family_but_not_from_other_members(tmp_path, tiny_config, scenario,
                                                                                     family):
    """Resumed with another family file of the same members (params/family_base_weighted.yaml) a run continues from
    its step, its simulator drawing from the new file; a family of other members, or none, is refused."""
    from uav_morl.learn.trainer import ResumeRefused
    family_run(tmp_path, tiny_config, scenario, family, total_steps=200, checkpoint_every=200).run(show_progress=False)
    weighted_file = ROOT / "params" / "family_base_weighted.yaml"
    weighted = Family.load(weighted_file)
    cfg = tiny_config(family=str(weighted_file), encoder="pooled", num_envs=4, total_steps=600, checkpoint_every=200)
    resumed = trainer_for(cfg, scenario, tmp_path, resume=True, family=weighted)
    assert resumed.progress.step == 200 and resumed.batch.family is weighted
    resumed.run(show_progress=False)
    assert resumed.progress.step == 600
    narrow = tmp_path / "narrow.yaml"
    narrow.write_text(weighted_file.read_text().replace("num_devices: [1, 16]", "num_devices: [1, 8]")
                      .replace("scenario_file: scenario.yaml", f"scenario_file: {ROOT / 'params' / 'scenario.yaml'}")
                      .replace("city_files: [city.npz]", f"city_files: [{ROOT / 'params' / 'city.npz'}]"))
    cfg = tiny_config(family=str(narrow), encoder="pooled", num_envs=4, total_steps=800, checkpoint_every=200)
    with pytest.raises(CheckpointMismatch, match="another scenario family"):
        trainer_for(cfg, scenario, tmp_path, resume=True, family=Family.load(narrow))
    cfg = tiny_config(family="", encoder="pooled", num_envs=4, total_steps=800)
    with pytest.raises(ResumeRefused, match="differs in: family"):
        trainer_for(cfg, scenario, tmp_path, resume=True)


def test_layer_normalised_critics_are_the_mlps_only_and_a_run_recorded_with_them_over_a_set_function_goes_on(
        tmp_path, tiny_config, scenario, family):
    """The set functions' critics have no layer normalisation: a config asking for it is refused in one line naming
    the key, and so is the network. A run whose records say ``critic_layer_norm: true`` over a set function (which
    configs could once say, to no effect) resumes under the config that says false, and its snapshots average as one
    run's."""
    from uav_morl.drivers.averaging import average_snapshots
    from uav_morl.learn import checkpoint
    from uav_morl.learn.config import ConfigError
    from uav_morl.learn.networks import TwinCritic
    from uav_morl.learn.trainer import snapshot_paths
    with pytest.raises(ConfigError, match="^training parameter 'critic_layer_norm' = true applies to the mlp critics "
                                          "only: encoder 'pooled' has no layer normalisation, so it must be false$"):
        tiny_config(family="family.yaml", encoder="pooled", critic_layer_norm=True)
    with pytest.raises(ValueError, match="layer_norm applies to the mlp critics only; encoder 'set' has none"):
        TwinCritic(4 + 6 * 3, 2, 5, [8], layer_norm=True, encoder="set")
    cfg = tiny_config(family=str(ROOT / "params" / "family.yaml"), encoder="pooled", num_envs=4, total_steps=200,
                      eval_every=100, checkpoint_every=200)
    trainer_for(cfg, scenario, tmp_path, resume=False, snapshots=True, family=family).run(show_progress=False)
    first = snapshot_paths(tmp_path)[0]
    for path in (tmp_path / "trainer_state.pt", first):          # the records as the earlier trainer wrote them
        payload = checkpoint.load(path)
        config = payload["config"] if "config" in payload else payload["meta"]["config"]
        assert config["critic_layer_norm"] is False
        config["critic_layer_norm"] = True
        checkpoint.save(path, payload)
    resumed = trainer_for(dataclasses.replace(cfg, total_steps=300), scenario, tmp_path, resume=True,
                          snapshots=True, family=family)
    assert resumed.progress.step == 200
    resumed.run(show_progress=False)
    paths = snapshot_paths(tmp_path)
    assert first in paths and len(paths) == 3
    assert average_snapshots(paths)["meta"]["averaged"]["snapshots"] == 3


def test_a_family_config_with_the_fixed_layout_networks_is_refused(tiny_config):
    from uav_morl.learn.config import ConfigError
    with pytest.raises(ConfigError, match="'family' = .* needs a set function: encoder 'set' or 'pooled', not 'mlp'"):
        tiny_config(family="family.yaml", encoder="mlp")


def test_the_generalist_config_is_the_shipped_config_over_the_family():
    """params/train/mosac_tau_family.yaml differs from the shipped specialist's config in the keys its header names
    (the family, the set function, critics without layer normalisation, no exploring starts, eager losses) and its
    name, nothing else."""
    import dataclasses

    from uav_morl.learn.config import TrainConfig
    generalist = TrainConfig.load(ROOT / "params" / "train" / "mosac_tau_family.yaml")
    specialist = TrainConfig.load(ROOT / "params" / "train" / "mosac_tau.yaml")
    differ = {f.name for f in dataclasses.fields(TrainConfig)
              if getattr(generalist, f.name) != getattr(specialist, f.name)}
    assert differ == {"name", "family", "encoder", "critic_layer_norm", "exploring_starts", "compile_losses"}
    assert (generalist.family, generalist.encoder) == ("../family.yaml", "pooled")
    assert generalist.guided_missions == specialist.guided_missions > 0
    weighted = TrainConfig.load(ROOT / "params" / "train" / "mosac_tau_family_base.yaml")
    assert {f.name for f in dataclasses.fields(TrainConfig)
            if getattr(weighted, f.name) != getattr(generalist, f.name)} == {"name", "family"}
    assert weighted.family == "../family_base_weighted.yaml"
    # the continuation starts from the shipped generalist's actor, its schedules where the shipped run ended
    continued = TrainConfig.load(ROOT / "params" / "train" / "mosac_tau_family_continued.yaml")
    assert {f.name for f in dataclasses.fields(TrainConfig)
            if getattr(continued, f.name) != getattr(weighted, f.name)} == {
        "name", "total_steps", "start_from", "critic_warmup_updates", "initial_alpha", "entropy_start",
        "temperature_start"}
    assert (ROOT / "params" / "train" / continued.start_from).resolve() == (
        ROOT / "params" / "policies" / "mosac_tau_generalist" / "policy.pt")
    assert (continued.entropy_start, continued.temperature_start) == (weighted.entropy_end, weighted.temperature_end)
    gently = TrainConfig.load(ROOT / "params" / "train" / "mosac_tau_family_continued_gently.yaml")
    assert {f.name for f in dataclasses.fields(TrainConfig)
            if getattr(gently, f.name) != getattr(continued, f.name)} == {
        "name", "total_steps", "critic_warmup_updates", "actor_lr"}
    assert gently.critic_warmup_updates > continued.critic_warmup_updates and gently.actor_lr < continued.actor_lr
    # the fork of the gentle run resumes from a copy of its state: only what a resume may change differs
    half = TrainConfig.load(ROOT / "params" / "train" / "mosac_tau_family_continued_gently_base_half.yaml")
    assert {f.name for f in dataclasses.fields(TrainConfig)
            if getattr(half, f.name) != getattr(gently, f.name)} == {"name", "family"}
    assert half.family == "../family_base_half.yaml"
