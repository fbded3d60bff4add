"""Trainer: checkpoints load safely and refuse another scenario; an interrupted run resumes bit for bit."""

import json

import numpy as np
import pytest
import torch

from uav_morl.learn import checkpoint
from uav_morl.learn.config import ConfigError, TrainConfig
from uav_morl.learn.policy import MosacPolicy
from uav_morl.learn.trainer import Trainer, resume_or_start
from uav_morl.references.tour import TourPolicy

TINY = dict(name="tiny", total_steps=400, num_envs=2, warmup_steps=100, updates_per_step=0.5, batch_size=16,
            buffer_size=1000, hidden=[16], eval_every=400, eval_placements=1, checkpoint_every=200, threads=1,
            temperature_start=3.0, temperature_end=1.0, temperature_decay_steps=300, entropy_start=0.6,
            entropy_end=0.3, entropy_decay_steps=300)


@pytest.mark.parametrize("imitation, guided, planned, source, average",
                         [(0.0, 0.0, 0.0, "all", 0.0), (1.0, 0.0, 0.0, "all", 0.0), (0.0, 0.5, 0.0, "all", 0.0),
                          (0.0, 0.5, 0.5, "all", 0.0), (1.0, 0.5, 1.0, "planned", 0.0),
                          (1.0, 0.5, 1.0, "planned", 0.05)])
def test_interrupted_run_resumes_exactly(tmp_path, scenario, world, imitation, guided, planned, source, average):
    cfg = TrainConfig(**dict(TINY, warmup_steps=20), self_imitation=imitation, self_imitation_critic=imitation / 10,
                      self_imitation_source=source, actor_average=average, guided_missions=guided,
                      guided_planned=planned)
    straight = Trainer(cfg, scenario, tmp_path / "straight", world=world)
    straight.run(show_progress=False)

    first = Trainer(cfg, scenario, tmp_path / "split", world=world)
    first.run(show_progress=False, stop_after=200)
    assert first.progress.step == 200
    second = resume_or_start(cfg, scenario, tmp_path / "split")
    assert second.progress.step == 200 and second.progress.updates == first.progress.updates
    second.run(show_progress=False)

    for a, b in zip(straight.agent.state_dict().values(), second.agent.state_dict().values()):
        assert torch.equal(a, b)
    assert torch.equal(straight.buffer.obs, second.buffer.obs)
    rows_a, rows_b = rows_of(tmp_path / "straight"), rows_of(tmp_path / "split")
    if imitation:
        assert torch.equal(straight.buffer.ret, second.buffer.ret) and straight.buffer.ret_valid.any()
        assert "sil_active" in straight.last_losses
    assert np.array_equal(straight.obs, second.obs)
    assert straight.progress.planned == second.progress.planned and (straight.progress.planned > 0) == (planned > 0)
    assert 0 <= rows_a[-1]["greedy_data_at_data_end"] <= 1
    assert rows_a[-1]["greedy_battery_at_energy_end"] >= scenario.shortest_path_cost
    keys = [k for k in rows_a[-1] if k.startswith(("greedy", "stochastic"))]
    assert [rows_a[-1][k] for k in keys] == [rows_b[-1][k] for k in keys]
    assert (tmp_path / "split" / "metrics.csv").read_text().count("\n") == 2   # header + one evaluation
    if average:                  # the averaged actor is part of the resumed state, and it is what policy.pt ships
        assert any(k.startswith("average_actor.") for k in second.agent.state_dict())
        shipped = checkpoint.load(tmp_path / "split" / "policy.pt")
        for name, value in second.agent.average_actor.state_dict().items():
            assert torch.equal(shipped["actor"][name], value)
            assert torch.equal(shipped["online_actor"][name], second.agent.actor.state_dict()[name])
        assert any(not torch.equal(shipped["actor"][k], shipped["online_actor"][k]) for k in shipped["actor"])
        # the training-time evaluation is of the averaged actor (what policy.pt ships), not of the online one
        from uav_morl.evaluation.fronts import evaluate_preference_policy
        final = MosacPolicy.load(tmp_path / "split" / "policy.pt", scenario)
        averaged = evaluate_preference_policy(world, final.act_batch, "averaged", placements=1)
        final.actor.load_state_dict(shipped["online_actor"])
        online = evaluate_preference_policy(world, final.act_batch, "online", placements=1)
        assert rows_b[-1]["greedy_hypervolume"] == pytest.approx(averaged.metrics["hypervolume"])
        assert np.abs(online.returns - averaged.returns).max() > 0


def rows_of(run):
    return [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]


def test_resume_with_another_config_is_refused(tmp_path, scenario, world):
    cfg = TrainConfig(**TINY)
    Trainer(cfg, scenario, tmp_path / "run", world=world).run(show_progress=False, stop_after=100)
    other = TrainConfig(**{**TINY, "batch_size": 32})
    with pytest.raises(ValueError, match="differs in: batch_size"):
        resume_or_start(other, scenario, tmp_path / "run")


@pytest.mark.parametrize("device_order", ["fixed", "nearest"])
def test_policy_checkpoint_round_trip_and_mismatch(tmp_path, scenario, world, device_order):
    cfg = TrainConfig(**TINY, device_order=device_order)
    trainer = Trainer(cfg, scenario, tmp_path / "run", world=world)
    trainer.run(show_progress=False, stop_after=200)
    policy = MosacPolicy.load(tmp_path / "run" / "policy.pt", scenario)
    assert policy.meta["observation_layout"][:2] == ["b_sc", "battery"] and policy.meta["num_devices"] == 6
    obs = np.random.default_rng(0).normal(size=(7, 40)).astype(np.float32)
    mask = np.ones((7, 5), np.uint8)
    w = np.tile([[0.3, 0.7]], (7, 1)).astype(np.float32)
    expected = trainer.agent.act(torch.from_numpy(obs), torch.from_numpy(w), torch.ones(7, 5, dtype=torch.bool),
                                 greedy=True).numpy()
    assert np.array_equal(policy.act_batch(obs, mask, w), expected)
    assert policy.actor.device_order == device_order
    with pytest.raises(checkpoint.CheckpointMismatch, match="initial_data = 3000.0 in the checkpoint, 2000.0"):
        MosacPolicy.load(tmp_path / "run" / "policy.pt", scenario.replace(initial_data=2000.0))
    with pytest.raises(checkpoint.CheckpointMismatch, match="K = 6 in the checkpoint, 4 in the scenario"):
        MosacPolicy.load(tmp_path / "run" / "policy.pt", scenario.replace(num_devices=4))


class NotATensor:
    pass


def test_unsafe_or_corrupt_checkpoints_are_refused(tmp_path):
    torch.save({"meta": NotATensor()}, tmp_path / "evil.pt")
    with pytest.raises(ValueError, match="not a readable uav_morl checkpoint"):
        checkpoint.load(tmp_path / "evil.pt")
    (tmp_path / "broken.pt").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="broken.pt: not a readable"):
        checkpoint.load(tmp_path / "broken.pt")


@pytest.mark.parametrize("key, value, message", [
    ("batch_size", 0, "'batch_size' must be a positive integer, got 0"),
    ("gamma", 1.5, "'gamma' must be a number in [0, 1], got 1.5"),
    ("entropy_start", 1.5, "'entropy_start' must be a number in [0, 1], got 1.5"),
    ("hidden", [], "'hidden' must be a list of positive widths"),
    ("critic_lr", -1.0, "'critic_lr' must be a positive number, got -1.0"),
    ("device_order", "sorted", "'device_order' must be one of fixed, nearest, got 'sorted'"),
    ("precision", "float16", "'precision' must be one of float32, bfloat16, got 'float16'"),
    ("guided_planned", -0.1, "'guided_planned' must be a number in [0, 1], got -0.1"),
    ("self_imitation_source", "best", "'self_imitation_source' must be one of all, planned, got 'best'"),
    ("self_imitation", -0.5, "'self_imitation' must be a non-negative number, got -0.5"),
    ("self_imitation_critic", float("nan"), "'self_imitation_critic' must be a non-negative number, got nan"),
    ("actor_average", 1.0, "'actor_average' must be a number in [0, 1), got 1.0"),
    ("actor_average", -0.01, "'actor_average' must be a number in [0, 1), got -0.01"),
    ("actor_average", "1e-4", "'actor_average' must be a number in [0, 1), got '1e-4'"),
])
def test_config_validation(key, value, message):
    with pytest.raises(ConfigError) as err:
        TrainConfig(**{key: value})
    assert message in str(err.value)
    with pytest.raises(ConfigError, match="unknown training parameter 'batchsize'"):
        TrainConfig.from_mapping({"batchsize": 3})


def test_shipped_configs_follow_the_paper():
    from pathlib import Path
    root = Path(__file__).parent.parent
    folder = root / "params" / "train"
    configs = {p.stem: TrainConfig.load(p) for p in sorted(folder.glob("*.yaml"))}
    assert set(configs) == {"mosac_tau", "mosac_h01", "mosac_h03", "mosac_h05", "mosac_h07"}
    for cfg in configs.values():
        assert (folder / cfg.scenario).resolve().exists()
        assert cfg.hidden == [256, 256] and cfg.num_preferences == 3 and 0 < cfg.updates_per_step <= 1.0
    tau = configs["mosac_tau"]
    assert (tau.entropy_start, tau.entropy_end, tau.temperature_start, tau.temperature_end) == (0.6, 0.3, 5.0, 1.5)
    assert tau.device_order == "nearest"
    for stem in ("mosac_h01", "mosac_h03", "mosac_h05", "mosac_h07"):
        cfg = configs[stem]
        h = int(stem[-2:]) / 10
        assert cfg.entropy_start == cfg.entropy_end == h and cfg.temperature_start == cfg.temperature_end == 1.0
        # the variants differ from MOSAC-τ in H, τ and the label only
        differ = {k for k, v in cfg.parameters().items() if tau.parameters()[k] != v}
        assert differ <= {"name", "entropy_start", "entropy_end", "temperature_start", "temperature_end"}
    # the shipped policy was trained with this config, at seed 3
    shipped = TrainConfig.load(root / "params" / "policies" / "mosac_tau" / "config.yaml")
    assert {k for k, v in tau.parameters().items() if shipped.parameters()[k] != v} == {"seed"}
    assert tau.total_steps == 1_000_000 and tau.actor_average > 0 and tau.guided_planned_random == 0


def test_self_imitation_from_planned_missions_only(scenario, world):
    """``self_imitation_source: planned``: the returns-to-go are those of missions the planner's tour flew, only."""
    with pytest.raises(ConfigError, match="'self_imitation_source' = 'planned' needs planned missions"):
        TrainConfig(**TINY, self_imitation=0.5, self_imitation_source="planned", guided_missions=0.5)
    base = dict(TINY, total_steps=600, self_imitation=0.5, guided_missions=0.5, guided_planned=0.5,
                warmup_policy="naive")
    valid = {}
    for source in ("all", "planned"):
        trainer = Trainer(TrainConfig(**base, self_imitation_source=source), scenario, "unused", world=world)
        toured = []
        while trainer.progress.step < 600:
            trainer.collect_and_update()
            toured.append(trainer.toured.copy())
        assert trainer.buffer.size == 600                               # nothing overwritten yet
        toured = np.concatenate(toured)                                 # row i = step i // 2 of stream i % 2
        valid[source] = trainer.buffer.ret_valid[:trainer.buffer.size].numpy()
        if source == "planned":
            assert valid[source].any() and toured[valid[source]].all()     # every valid row was flown by a tour
    assert valid["all"].sum() > valid["planned"].sum()               # Naive's arrived missions count under "all"


@pytest.mark.parametrize("planned_random", [0.0, 0.5])
def test_planned_missions_fly_the_tour_as_planned(scenario, world, planned_random):
    """``guided_planned_random``: a planned mission takes a random action with that chance, not ``warmup_random``'s
    (at 0, every action is the tour's own), not ``warmup_random``'s (1 here)."""
    import copy
    cfg = TrainConfig(**dict(TINY, warmup_steps=1000), warmup_policy="naive", guided_missions=0.5,
                      guided_planned=1.0, warmup_random=1.0, guided_planned_random=planned_random)
    trainer = Trainer(cfg, scenario, "unused", world=world)
    flown = []
    step = trainer.batch.step
    trainer.batch.step = lambda actions: flown.append(actions.copy()) or step(actions)
    trainer.collect_and_update()                        # plans every mission's tour at its first slot
    same = total = 0
    for _ in range(200):
        rules = copy.deepcopy(trainer.warmup_rules)
        planned = [e for e, rule in enumerate(rules) if not rule.pending]
        expected = {e: rules[e].act(trainer.obs[e], trainer.mask[e]) for e in planned}
        trainer.collect_and_update()
        for e in planned:
            total += 1
            same += int(flown[-1][e] == expected[e])
    assert total > 300
    if planned_random == 0:
        assert same == total                            # the tour's every action, none random
    else:
        assert same < total                             # random actions among the tour's
    with pytest.raises(ConfigError, match="'guided_planned_random' must be a number in \\[0, 1\\], got 1.5"):
        TrainConfig(guided_planned_random=1.5)
