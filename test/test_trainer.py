"""Trainer: checkpoints load safely and refuse another scenario; an interrupted run resumes bit for bit; guided
missions fly the demonstrator's actions; configs are validated by name."""

import copy
import json
import os

import numpy as np
import pytest
import torch

from uav_morl.drivers.training import trainer_for
from uav_morl.learn import checkpoint
from uav_morl.learn.config import RETIRED, ConfigError, TrainConfig, as_run
from uav_morl.learn.policy import MosacPolicy
from uav_morl.learn.trainer import Trainer, resume_or_start
from uav_morl.references.demonstrator import NAIVE_RANDOM


@pytest.mark.parametrize("imitation, guided, planned, source, average",
                         [(0.0, 0.0, 0.0, "all", 0.0), (1.0, 0.0, 0.0, "all", 0.0), (0.0, 1.0, 0.0, "all", 0.0),
                          (0.0, 1.0, 0.5, "all", 0.0), (1.0, 1.0, 1.0, "planned", 0.0),
                          (1.0, 1.0, 1.0, "planned", 0.05)])
def test_interrupted_run_resumes_exactly(tmp_path, scenario, world, tiny_config, imitation, guided, planned, source,
                                         average):
    cfg = tiny_config(warmup_steps=20, self_imitation=imitation, self_imitation_critic=imitation / 10,
                      self_imitation_source=source, actor_average=average, guided_missions=guided,
                      guided_planned=planned)
    straight = trainer_for(cfg, scenario, tmp_path / "straight", world=world)
    flown = []                                 # the rows a planned tour flew, step by step
    collect = straight.collect_and_update
    straight.collect_and_update = lambda: collect() or flown.append(straight.planned.copy())
    straight.run(show_progress=False)

    first = trainer_for(cfg, scenario, tmp_path / "split", world=world)
    first.run(show_progress=False, stop_after=200)
    assert first.progress.step == 200
    second = trainer_for(cfg, scenario, tmp_path / "split", world=world)
    assert second.progress.step == 200 and second.progress.updates == first.progress.updates
    assert second.demonstrator.state() == first.demonstrator.state()
    second.run(show_progress=False)

    for a, b in zip(straight.agent.state_dict().values(), second.agent.state_dict().values()):
        assert torch.equal(a, b)
    assert torch.equal(straight.buffer.obs, second.buffer.obs)
    rows_a, rows_b = rows_of(tmp_path / "straight"), rows_of(tmp_path / "split")
    if imitation:
        assert torch.equal(straight.buffer.ret, second.buffer.ret) and straight.buffer.ret_valid.any()
        assert "sil_active" in straight.last_losses
    assert np.array_equal(straight.obs, second.obs)
    assert straight.demonstrator.state() == second.demonstrator.state()
    assert np.any(flown) == (guided * planned > 0)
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


def test_a_run_stopped_between_checkpoints_saves_there_and_resumes_exactly(tmp_path, scenario, world, tiny_config):
    """A stop (Ctrl-C or SIGTERM in ``uav-morl train``) is taken after the step in progress: the state is saved at
    that step, not at the last checkpoint, and the resumed run ends as the uninterrupted one."""
    cfg = tiny_config(warmup_steps=20, self_imitation=1.0, guided_missions=1.0, guided_planned=0.5)
    straight = trainer_for(cfg, scenario, tmp_path / "straight", world=world)
    straight.run(show_progress=False)
    first = trainer_for(cfg, scenario, tmp_path / "split", world=world)
    first.run(show_progress=False, stop=lambda: first.progress.step >= 120)
    assert first.progress.step % cfg.checkpoint_every and first.progress.step < cfg.total_steps
    second = trainer_for(cfg, scenario, tmp_path / "split", world=world)
    assert second.progress.step == first.progress.step and second.progress.updates == first.progress.updates
    second.run(show_progress=False)
    for a, b in zip(straight.agent.state_dict().values(), second.agent.state_dict().values()):
        assert torch.equal(a, b)
    assert torch.equal(straight.buffer.obs, second.buffer.obs) and np.array_equal(straight.obs, second.obs)
    untimed = [[{k: v for k, v in row.items() if not k.endswith("_s")} for row in rows_of(tmp_path / run)]
               for run in ("straight", "split")]
    assert untimed[0] == untimed[1] and len(untimed[0]) >= 1


def test_the_first_signal_asks_the_run_to_stop_and_a_second_acts_as_before():
    import signal

    from uav_morl.drivers.training import stop_on_signals
    seen = []
    before = signal.signal(signal.SIGTERM, lambda *a: seen.append("as before"))
    sigint = signal.signal(signal.SIGINT, signal.default_int_handler)   # Python's own, even under a job started with &
    try:
        with stop_on_signals() as asked:
            assert not asked()
            signal.raise_signal(signal.SIGTERM)
            assert asked() and seen == []
            signal.raise_signal(signal.SIGTERM)
            assert seen == ["as before"]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        signal.signal(signal.SIGINT, signal.SIG_IGN)     # as for a job started with & : Ctrl-C stays ignored
        with stop_on_signals() as asked:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            signal.raise_signal(signal.SIGINT)
            assert not asked()
    finally:
        signal.signal(signal.SIGTERM, before)
        signal.signal(signal.SIGINT, sigint)


def rows_of(run):
    return [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]


def test_resume_with_another_config_is_refused(tmp_path, scenario, world, tiny_config):
    cfg = tiny_config()
    Trainer(cfg, scenario, tmp_path / "run", world=world).run(show_progress=False, stop_after=100)
    other = tiny_config(batch_size=32)
    with pytest.raises(ValueError, match="differs in: batch_size"):
        resume_or_start(other, scenario, tmp_path / "run")


@pytest.mark.parametrize("device_order", ["fixed", "nearest"])
def test_policy_checkpoint_round_trip_and_mismatch(tmp_path, scenario, world, tiny_config, device_order):
    cfg = tiny_config(device_order=device_order)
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
    ("precision", "float16", "'precision' must be one of auto, float32, bfloat16, got 'float16'"),
    ("guided_planned", -0.1, "'guided_planned' must be a number in [0, 1], got -0.1"),
    ("self_imitation_source", "best", "'self_imitation_source' must be one of all, planned, got 'best'"),
    ("self_imitation", -0.5, "'self_imitation' must be a non-negative number, got -0.5"),
    ("self_imitation_critic", float("nan"), "'self_imitation_critic' must be a non-negative number, got nan"),
    ("actor_average", 1.0, "'actor_average' must be a number in [0, 1), got 1.0"),
    ("actor_average", -0.01, "'actor_average' must be a number in [0, 1), got -0.01"),
    ("actor_average", "1e-4", "'actor_average' must be a number in [0, 1), got '1e-4'"),
    ("polyak", 0.0, "'polyak' must be a number in (0, 1], got 0.0"),
    ("warmup_steps", -1, "'warmup_steps' must be a non-negative integer, got -1"),
    ("threads", True, "'threads' must be a positive integer or auto, got True"),
    ("threads", "all", "'threads' must be a positive integer or auto, got 'all'"),
    ("critic_layer_norm", "yes", "'critic_layer_norm' must be true or false, got 'yes'"),
    ("exploring_starts", "half", "'exploring_starts' must be a number in [0, 1], got 'half'"),
    ("name", 7, "'name' must be a string, got 7"),
    ("seed", 999_999, "'seed' = 999999 would reach the evaluation seeds"),
    ("hidden", [1] * 98 + [0], "'hidden' must be a list of positive widths, got [" + "1, " * 18 + "1,...\n"),
])
def test_config_validation(key, value, message):
    with pytest.raises(ConfigError) as err:
        TrainConfig(**{key: value})
    assert message in str(err.value) + "\n"
    with pytest.raises(ConfigError, match="unknown training parameter 'batchsize'"):
        TrainConfig.from_mapping({"batchsize": 3})


def test_shipped_configs_follow_the_paper():
    from pathlib import Path
    root = Path(__file__).parent.parent
    folder = root / "params" / "train"
    configs = {p.stem: TrainConfig.load(p) for p in sorted(folder.glob("*.yaml"))}
    demonstrated = {"mosac_tau", "mosac_h01", "mosac_h03", "mosac_h05", "mosac_h07"}
    # the paper's variants and the attention generalist: test_paper_configs.py; the generalist over the family and
    # its base-weighted continuations: test_family_training.py
    assert set(configs) == demonstrated | {f"{stem}_paper" for stem in demonstrated} | {
        "mosac_tau_family", "mosac_tau_family_attention", "mosac_tau_family_base", "mosac_tau_family_continued",
        "mosac_tau_family_continued_gently", "mosac_tau_family_continued_gently_base_half"}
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
    # the shipped policy was trained with this config, at seed 3, under its former name, in bf16 on one thread (what
    # its config.yaml records; this config's auto chooses on the machine it runs on)
    shipped = TrainConfig.load(root / "params" / "policies" / "mosac_tau" / "config.yaml")
    assert {k for k, v in tau.parameters().items() if shipped.parameters()[k] != v} == {
        "seed", "name", "precision", "threads"}
    assert (shipped.name, shipped.precision, shipped.threads) == ("MOSAC-tau", "bfloat16", 1)
    assert (tau.name, tau.precision, tau.threads) == ("MOSAC-τ (demonstrated)", "auto", "auto")
    assert tau.total_steps == 1_000_000 and tau.actor_average > 0


def test_self_imitation_from_planned_missions_only(scenario, world, tiny_config):
    """``self_imitation_source: planned``: the returns-to-go are those of missions the planner's tour flew, only."""
    with pytest.raises(ConfigError, match="'self_imitation_source' = 'planned' needs planned missions"):
        tiny_config(self_imitation=0.5, self_imitation_source="planned", guided_missions=0.5)
    valid = {}
    for source in ("all", "planned"):
        cfg = tiny_config(num_envs=4, total_steps=1200, buffer_size=2000, warmup_steps=40, self_imitation=0.5,
                          guided_missions=1.0, guided_planned=0.5, self_imitation_source=source)
        trainer = trainer_for(cfg, scenario, "unused", resume=False, world=world)
        planned = []
        while trainer.progress.step < cfg.total_steps:
            trainer.collect_and_update()
            planned.append(trainer.planned.copy())
        assert trainer.buffer.size == 1200                              # nothing overwritten yet
        planned = np.concatenate(planned)                               # row i = step i // 4 of stream i % 4
        valid[source] = trainer.buffer.ret_valid[:trainer.buffer.size].numpy()
        if source == "planned":
            assert valid[source].any() and planned[valid[source]].all()     # every valid row was flown by a tour
        else:
            assert (valid[source] & ~planned).any()                     # the Naive family's and π's arrivals count
    assert valid["all"].sum() > valid["planned"].sum()


def test_guided_missions_need_a_demonstrator(scenario, world, tiny_config):
    with pytest.raises(ValueError, match="'guided_missions' = 0.5 needs a demonstrator"):
        Trainer(tiny_config(guided_missions=0.5), scenario, "unused", world=world)


@pytest.mark.parametrize("planned, chance", [(1.0, 0.0), (0.0, NAIVE_RANDOM)])
def test_guided_missions_fly_the_demonstrators_actions_and_random_ones_at_its_rate(scenario, world, tiny_config,
                                                                                   planned, chance):
    """In a guided mission the trainer flies the demonstrator's action, replaced by a uniformly random valid one with
    the probability the mission's rule has: 0 for the planner's tours (every action the tour's own), 0.2 for the
    Naive family's; the random choice and the replacement are the trainer's generator's next draws. Checked action
    by action against a copy of the demonstrator and of the generator."""
    cfg = tiny_config(num_envs=4, warmup_steps=0, guided_missions=1.0, guided_planned=planned)
    trainer = trainer_for(cfg, scenario, "unused", resume=False, world=world)
    trainer.guided[:] = True                   # the missions in flight are guided too
    flown = []
    step = trainer.batch.step
    trainer.batch.step = lambda actions: flown.append(actions.copy()) or step(actions)
    shared = {id(world): world, id(scenario): scenario}
    replaced = total = 0
    for _ in range(120):
        twin, rng = copy.deepcopy(trainer.demonstrator, dict(shared)), copy.deepcopy(trainer.rng)
        mask = trainer.mask.copy()
        uniform = (rng.random(mask.shape) * mask).argmax(axis=1)          # the trainer's draws, in its order
        guided = trainer.guided.copy()
        own, toured, chances = twin.act(guided, trainer.obs, mask, trainer.batch.state, trainer.preference)
        explore = rng.random(len(uniform)) < chances
        trainer.collect_and_update()
        expected = np.where(explore, uniform, own)
        assert np.array_equal(flown[-1][guided], expected[guided])
        assert np.array_equal(trainer.planned, toured & guided) and (toured[guided] == (planned > 0)).all()
        assert mask[np.arange(len(mask)), flown[-1]].all()
        assert np.allclose(chances[guided], chance)
        replaced += int((explore & guided).sum())
        total += int(guided.sum())
    assert total > 300
    assert abs(replaced / total - chance) < 0.1


def test_retired_options_load_at_their_no_op_values_only(tmp_path, scenario, world, tiny_config):
    """A config or a trainer state naming a retired option is read without it when it holds the value at which the
    option changes nothing, and refused, naming it, at any other value."""
    cfg = TrainConfig.from_mapping({**tiny_config().parameters(), **RETIRED})
    assert cfg == tiny_config()
    with pytest.raises(ConfigError, match="'n_step' = 3 is a retired option: the trainer runs as with "
                                          "n_step = 1"):
        TrainConfig.from_mapping({"n_step": 3})
    with pytest.raises(ConfigError, match="'serving_points' = True is a retired option"):
        TrainConfig.from_mapping({"serving_points": True})
    with pytest.raises(ConfigError, match="'entropy_backup' = 0 is a retired option"):      # 0 is not false here
        TrainConfig.from_mapping({"entropy_backup": 0})
    run = tmp_path / "run"
    trainer_for(tiny_config(), scenario, run, world=world).run(show_progress=False, stop_after=100)
    state = checkpoint.load(run / "trainer_state.pt")
    state["config"] = {**state["config"], "warmup_policy": "naive"}
    checkpoint.save(run / "trainer_state.pt", state)
    with pytest.raises(ConfigError, match="'warmup_policy' = 'naive' is a retired option"):
        trainer_for(tiny_config(), scenario, run, world=world)
    state["config"]["warmup_policy"] = "uniform"
    checkpoint.save(run / "trainer_state.pt", state)
    assert trainer_for(tiny_config(), scenario, run, world=world).progress.step == 100


@pytest.mark.parametrize("name", ["mosac_tau", "mosac_tau_generalist"])
def test_a_shipped_policy_loads_and_its_config_names_no_retired_option(name):
    """The config beside a shipped policy is the one its checkpoint records, as it ran (:func:`as_run`), and loads."""
    from pathlib import Path
    folder = Path(__file__).parent.parent / "params" / "policies" / name
    import yaml
    written = yaml.safe_load((folder / "config.yaml").read_text())["mosac_trainer"]["ros__parameters"]
    assert not set(written) & set(RETIRED)
    meta = checkpoint.load(folder / "policy.pt")["meta"]
    assert TrainConfig.from_mapping(as_run(meta["config"])) == TrainConfig.load(folder / "config.yaml")


def test_the_trainer_leaves_the_thread_count_to_its_driver(scenario, world, tiny_config):
    threads = torch.get_num_threads()
    Trainer(tiny_config(threads=threads + 1), scenario, "unused", world=world)
    assert torch.get_num_threads() == threads


def test_a_run_started_with_auto_records_its_choice_and_resumes_with_it(tmp_path, scenario, world, tiny_config):
    cfg, run = tiny_config(precision="auto", threads="auto"), tmp_path / "run"
    first = trainer_for(cfg, scenario, run, world=world)
    first.run(show_progress=False, stop_after=100)
    chosen = TrainConfig.load(run / "config.yaml")          # the run folder's config names what auto became
    assert chosen.precision in ("float32", "bfloat16") and chosen.threads == len(os.sched_getaffinity(0))
    assert chosen == first.cfg and checkpoint.load(run / "policy.pt")["meta"]["config"]["precision"] == chosen.precision
    assert f"# precision: {chosen.precision} (requested auto: " in (run / "config.yaml").read_text()
    resumed = trainer_for(cfg, scenario, run, world=world)  # auto matches the start's choice, and keeps it
    assert resumed.progress.step == 100 and resumed.cfg == chosen
    resumed.run(show_progress=False, stop_after=200)
    assert f"# precision: {chosen.precision} (requested auto: " in (run / "config.yaml").read_text()
    assert trainer_for(chosen, scenario, run, world=world).progress.step == 200     # the explicit choice resumes too
    assert trainer_for(tiny_config(precision="auto", threads="auto", name="relabelled"), scenario, run,
                       world=world).progress.step == 200                             # and a new name is only a label
    other = "bfloat16" if chosen.precision == "float32" else "float32"
    with pytest.raises(ValueError, match="differs in: precision"):
        trainer_for(tiny_config(precision=other, threads="auto"), scenario, run, world=world)


def test_a_run_paced_by_seconds_is_evaluated_by_its_training_seconds_and_ends_at_its_budget(tmp_path, scenario, world,
                                                                                            tiny_config):
    from uav_morl.evaluation.pacing import Pacing

    config = tiny_config(total_steps=10**7, eval_every=10**7, checkpoint_every=10**7)
    trainer = trainer_for(config, scenario, tmp_path, resume=False, world=world)
    rows = []
    trainer.run(show_progress=False, pacing=Pacing(10**7, eval_seconds=1.0, seconds=3.0), on_evaluation=rows.append)
    train_s = [r["train_s"] for r in rows]
    # an evaluation each second of training, and one more where the budget ends, however soon after the one
    # before (a loaded machine may take a second's steps in one: two evaluations then, 2.6 s apart, as measured
    # beside two trainings on one core)
    before_end = train_s[:-1]
    assert 2 <= len(rows) <= 4 and train_s[-1] >= 3.0 > before_end[-1]
    assert all(b - a >= 0.99 for a, b in zip(before_end, before_end[1:])) and before_end[0] >= 0.99
    assert rows[-1]["step"] == trainer.progress.step < 10**7          # ended by its seconds, its end evaluated
    assert [json.loads(line)["step"] for line in (tmp_path / "metrics.jsonl").read_text().splitlines()] == \
        [r["step"] for r in rows]
