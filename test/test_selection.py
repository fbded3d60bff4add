"""Snapshot selection (`uav-morl select`): a run with snapshots keeps one policy per evaluation and trains the same
as one without; the rule ranks the battery and Naive constraints first, then the data end, then hypervolume; the
figures it ranks by are the evaluation's own."""

import csv
import json

import pytest
import torch

from uav_morl.cli import main
from uav_morl.evaluation.fronts import evaluate_preference_policy
from uav_morl.references.naive import evaluate_naive
from uav_morl.evaluation.metrics import covered
from uav_morl.learn.policy import MosacPolicy
from uav_morl.drivers.selection import Candidate, Targets, judge, ranked, snapshots_of, write_selection
from uav_morl.learn.trainer import Trainer, snapshot_path

SMALL = dict(name="small", total_steps=600, eval_every=200, checkpoint_every=600,
             actor_average=0.05)            # the tiny run, evaluated three times, with an averaged actor


@pytest.fixture(scope="module")
def snapshot_run(tmp_path_factory, scenario, world, tiny_config):
    out = tmp_path_factory.mktemp("runs")
    plain = Trainer(tiny_config(**SMALL), scenario, out / "plain", world=world)
    plain.run(show_progress=False)
    kept = Trainer(tiny_config(**SMALL), scenario, out / "kept", world=world, snapshots=True)
    kept.run(show_progress=False)
    return plain, kept


def test_snapshots_are_kept_at_every_evaluation_and_change_no_training(snapshot_run):
    plain, kept = snapshot_run
    assert not (plain.out / "snapshots").exists()
    assert [p.name for p in snapshots_of([kept.out])] == ["step_0000200.pt", "step_0000400.pt", "step_0000600.pt"]
    for a, b in zip(plain.agent.state_dict().values(), kept.agent.state_dict().values()):
        assert torch.equal(a, b)
    assert (plain.out / "metrics.jsonl").read_text().count("\n") == 3
    plain_rows = [json.loads(x) for x in (plain.out / "metrics.jsonl").read_text().splitlines()]
    kept_rows = [json.loads(x) for x in (kept.out / "metrics.jsonl").read_text().splitlines()]
    assert [r["greedy_hypervolume"] for r in plain_rows] == [r["greedy_hypervolume"] for r in kept_rows]
    last = torch.load(snapshot_path(kept.out, 600), weights_only=True)
    assert last["meta"]["step"] == 600
    for name, value in kept.agent.deployed_actor.state_dict().items():     # the deployed (averaged) actor
        assert torch.equal(last["actor"][name], value)
    assert any(not torch.equal(last["actor"][k], v) for k, v in kept.agent.actor.state_dict().items())


def candidate(step, hv, data, battery, naive=7, run="r"):
    return Candidate(f"{run}/snapshots/step_{step:07d}.pt", run, step, hv, data, battery, naive, 7)


def test_rule_ranks_constraints_then_the_data_end_then_hypervolume():
    targets = Targets()
    high_hv = candidate(100, 0.53, 0.90, 32.0)
    more_data = candidate(200, 0.50, 0.92, 34.0)
    more_data_better_hv = candidate(300, 0.51, 0.92, 33.0)
    naive_missed = candidate(400, 0.60, 0.99, 32.0, naive=6)
    too_much_battery = candidate(500, 0.60, 0.99, 34.5)
    order = ranked([high_hv, more_data, naive_missed, too_much_battery, more_data_better_hv], targets)
    assert order[:3] == [more_data_better_hv, more_data, high_hv]      # equal data: the higher hypervolume first
    assert [c.constraints_met(targets) for c in order] == [2, 2, 2, 1, 1]
    assert order[3] is naive_missed                                   # 1 of 2 each: the earlier step (equal figures)
    tie = ranked([candidate(500, 0.5, 0.97, 32.0), candidate(300, 0.5, 0.97, 32.0)], targets)
    assert tie[0].step == 300
    assert [c.targets_met(targets) for c in (high_hv, candidate(1, 0.5, 0.95, 34.0), too_much_battery)] == [2, 3, 2]
    assert too_much_battery.constraints_met(Targets(battery_units=35.0)) == 2


@pytest.mark.parametrize("kwargs, message", [(dict(data_share=1.5), "'data_share' = 1.5"),
                                             (dict(data_share=0.0), "'data_share' = 0.0"),
                                             (dict(battery_units=-1.0), "'battery_units' = -1.0")])
def test_bad_targets_are_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Targets(**kwargs)


def test_a_run_without_snapshots_is_named(tmp_path):
    (tmp_path / "bare").mkdir()
    with pytest.raises(FileNotFoundError, match="bare.*--snapshots"):
        snapshots_of([tmp_path / "bare"])
    with pytest.raises(ValueError, match="no candidates"):
        ranked([], Targets())


def test_judged_figures_are_the_evaluations_and_the_choice_is_copied(tmp_path, snapshot_run, world):
    _, kept = snapshot_run
    paths = snapshots_of([kept.out])
    judged = judge(world, paths, placements=2, seed_base=1_000_000, show_progress=False)
    naive = evaluate_naive(world, placements=2, seed_base=1_000_000).returns
    for path, c in zip(paths, judged):
        report = evaluate_preference_policy(world, MosacPolicy.load(path, world.scenario).act_batch, "x",
                                            placements=2, seed_base=1_000_000)
        assert c.hypervolume == report.metrics["hypervolume"]
        assert (c.data_share, c.battery_units) == report.ends()
        assert c.naive_covered == int(covered(report.front(), naive).sum()) and c.naive_points == len(naive)
        assert c.step == int(path.stem.split("_")[1])
    chosen = write_selection(tmp_path / "sel", judged, Targets(), placements=2, seed_base=1_000_000)
    assert chosen is ranked(judged, Targets())[0]
    assert (tmp_path / "sel" / "policy.pt").read_bytes() == open(chosen.path, "rb").read()
    rows = list(csv.DictReader(open(tmp_path / "sel" / "selection.csv")))
    assert [int(r["step"]) for r in rows] == [c.step for c in ranked(judged, Targets())]
    assert json.loads((tmp_path / "sel" / "selection.json").read_text())["chosen"]["step"] == chosen.step


def test_covered_is_weak_dominance():
    front = [[0.5, -0.4], [0.9, -0.8]]
    assert covered(front, [[0.5, -0.4], [0.6, -0.5], [0.4, -0.9], [0.95, -0.9]]).tolist() == [True, False, True,
                                                                                             False]


def test_select_command(tmp_path, snapshot_run, capsys):
    _, kept = snapshot_run
    assert main(["select", str(kept.out), "--out", str(tmp_path / "sel"), "--placements", "1", "--quiet"]) == 0
    chosen = json.loads((tmp_path / "sel" / "selection.json").read_text())["chosen"]
    assert chosen["path"].startswith(str(kept.out)) and "selected" in capsys.readouterr().out
    assert (tmp_path / "sel" / "policy.pt").exists()
    with pytest.raises(ValueError, match="'data_share' = 2.0"):
        main(["select", str(kept.out), "--out", str(tmp_path / "bad"), "--data-target", "2"])
