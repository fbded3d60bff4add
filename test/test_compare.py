"""``uav-morl compare`` / ``sweep``: learners × seeds as Ray Tune trials at one budget, evaluated by one protocol,
tabled and plotted; a trial that raises is reported by name while the others finish (an interrupted comparison
restored: test_compare_restore.py; bad requests: test_compare_requests.py).

The budgets are tiny: these check the pipeline and the sanity of its outputs, not the learners' quality."""

import csv
from pathlib import Path

import pytest
import yaml

from uav_morl.drivers.compare import compare
from uav_morl.drivers.trials import TrialSpec, budget_config
from uav_morl.learn.config import TRAINER_NODE, TrainConfig
from uav_morl.scenario import DEFAULT_SCENARIO_FILE

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module", autouse=True)
def ray_stopped_after():
    """The in-process comparisons start Ray in this process; it stops with the module, not with the session."""
    yield
    import ray
    ray.shutdown()


def write_config(path: Path, tiny_config, **overrides) -> Path:
    path.write_text(yaml.safe_dump({TRAINER_NODE: {"ros__parameters": tiny_config(**overrides).parameters()}}))
    return path


def test_budget_config_scales_the_schedules_to_the_budget():
    tau = TrainConfig.load(ROOT / "params/train/mosac_tau.yaml")
    small = budget_config(tau, 50_000, seed=3, eval_every=10_000, placements=2)
    assert (small.total_steps, small.seed, small.eval_every, small.eval_placements) == (50_000, 3, 10_000, 2)
    assert small.temperature_decay_steps == tau.temperature_decay_steps // 10
    assert small.entropy_decay_steps == tau.entropy_decay_steps // 10 and small.warmup_steps == 1_000
    assert (small.temperature_start, small.entropy_start, small.batch_size) == \
        (tau.temperature_start, tau.entropy_start, tau.batch_size)
    assert budget_config(tau, 500_000, 0, 20_000, 5).temperature_decay_steps == tau.temperature_decay_steps


def test_compare_trains_mosac_and_a_baseline_and_reports_a_failing_trial_by_name(tmp_path, tiny_config, world):
    pytest.importorskip("morl_baselines", reason="the comparison needs `pip install .[baselines]` "
                                                  "(scripts/test.sh installs it)")
    from uav_morl.drivers.tuning import read_trials, run_trials

    good = write_config(tmp_path / "tiny.yaml", tiny_config, total_steps=240)
    summary = compare(world, [str(good), "envelope"], steps=240, seeds=[0], eval_every=120, placements=1,
                      out=tmp_path / "out", params_dir=ROOT / "params", log=lambda *a: None, show_progress=False)
    out = tmp_path / "out"
    for name in ("curves.csv", "table.csv", "table.md", "fronts.csv", "fig1_learning_curves.png",
                 "fig2_fronts.png", "summary.json", "comparison.json"):
        assert (out / name).stat().st_size > 0, name
    rows = list(csv.DictReader(open(out / "curves.csv")))
    for name in ("tiny", "envelope"):
        mine = [r for r in rows if r["algorithm"] == name]
        assert [int(r["step"]) for r in mine] == [120, 240], name
        assert 0 < float(mine[0]["train_s"]) < float(mine[1]["train_s"]), name
        for r in mine:
            assert 0.0 <= float(r["greedy_hypervolume"]) <= 1.0 and -1.0 <= float(r["greedy_eum"]) <= 1.0
    table = {r["key"]: r for r in summary["table"]}
    assert {"tiny", "envelope", "naive", "planner"} == set(table) and summary["failures"] == {}
    assert table["planner"]["planner_gap"] == 1.0 and 0.5 < table["naive"]["planner_gap"] < 1.0
    assert all(table[k]["steps_mean"] == 240 and table[k]["steps_per_s"] > 0 for k in ("tiny", "envelope"))
    md = (out / "table.md").read_text()
    assert "| Envelope | 1 | 240 |" in md and "| Planner (reference) |" in md

    # a trial whose config breaks when it starts: reported by name, the other trial runs to its end
    broken = tmp_path / "broken.yaml"
    broken.write_text(f"{TRAINER_NODE}: [")
    specs = [TrialSpec(learner=name, seed=0, steps=120, placements=1, scenario_file=str(DEFAULT_SCENARIO_FILE),
                       runs_dir=str(tmp_path / "failing" / "runs"), config_file=str(path), eval_every=120)
             for name, path in (("tiny", good), ("broken", broken))]
    run_trials(specs, tmp_path / "failing", log=lambda *a: None)
    records = {r.spec.name: r for r in read_trials(tmp_path / "failing")}
    assert records["broken seed 0"].state == "failed" and "not valid YAML" in records["broken seed 0"].error
    assert records["tiny seed 0"].state == "finished" and [r["step"] for r in records["tiny seed 0"].rows] == [120]


def test_a_finished_trial_run_again_stands_for_it_and_the_first_run_is_named(tmp_path, tiny_config, world):
    from uav_morl import UserError

    config = write_config(tmp_path / "tiny.yaml", tiny_config, total_steps=240)
    args = dict(world=world, algorithms=[str(config)], steps=240, seeds=[0, 1], eval_every=120, placements=1,
                out=tmp_path / "out", params_dir=ROOT / "params", planner=False, log=lambda *a: None,
                show_progress=False)
    first = compare(**args)
    out = tmp_path / "out"
    with pytest.raises(UserError, match="--rerun tiny:7: no such trial in .*; its trials are tiny:0, tiny:1"):
        compare(**args, rerun=[("tiny", 7)])
    with pytest.raises(UserError, match="--rerun runs trials and --report runs none"):
        compare(**args, rerun=[("tiny", 1)], report_only=True)
    assert not (out / "reruns").exists()                     # refused before anything ran

    again = compare(**args, rerun=[("tiny", 1)])
    assert again["replaced"] == ["tiny seed 1"] and first["replaced"] == []
    rows = list(csv.DictReader(open(out / "reruns" / "1" / "runs" / "tiny" / "seed1" / "metrics.csv")))
    earlier = list(csv.DictReader(open(out / "runs" / "tiny" / "seed1" / "metrics.csv")))   # stays on disk
    assert [int(r["step"]) for r in rows] == [120, 240]        # the rerun's own run, from scratch: the same
    assert [r["greedy_eum"] for r in rows] == [r["greedy_eum"] for r in earlier]   # evaluations as the first
    curves = list(csv.DictReader(open(out / "curves.csv")))
    assert sorted((r["seed"], r["step"]) for r in curves) == [("0", "120"), ("0", "240"), ("1", "120"), ("1", "240")]
    table = (out / "table.md").read_text()
    assert "Run again (the earlier run is not in the table): tiny seed 1, first run at step 240" in table
    # a restore afterwards has nothing left to run, and the rerun still stands for the trial
    restored = compare(**args, restore=True)
    assert restored["replaced"] == ["tiny seed 1"] and (out / "table.md").read_text().split("\n")[1:] == \
        table.split("\n")[1:]
    assert not (out / "reruns" / "2").exists()
