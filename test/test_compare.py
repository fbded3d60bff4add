"""``uav-morl compare`` / ``sweep``: learners × seeds as Ray Tune trials at one budget, evaluated by one protocol,
tabled and plotted; an interrupted comparison restored ends where an uninterrupted one does; a trial that raises is
reported by name while the others finish (bad requests: test_compare_requests.py).

The budgets are tiny: these check the pipeline and the sanity of its outputs, not the learners' quality."""

import csv
import os
import signal
import subprocess
import sys
import time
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


def sweep(out: Path, configs: list[Path], *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "uav_morl.cli", "sweep", "--configs", *map(str, configs),
                             "--steps", "800", "--eval-every", "200", "--placements", "1", "--no-planner",
                             "--concurrency", "1", "--quiet", "--out", str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})


def curves(out: Path) -> list[tuple]:
    """Each evaluation's learner, seed, step, updates and greedy indicators (the training seconds differ)."""
    return [(r["algorithm"], r["seed"], r["step"], r["updates"], r["greedy_hypervolume"], r["greedy_eum"],
             r["greedy_sparsity"]) for r in csv.DictReader(open(out / "curves.csv"))]


def test_an_interrupted_sweep_restored_ends_as_an_uninterrupted_one(tmp_path, tiny_config):
    configs = [write_config(tmp_path / "tiny_a.yaml", tiny_config, total_steps=800),
               write_config(tmp_path / "tiny_b.yaml", tiny_config, total_steps=800, hidden=[8])]
    whole = sweep(tmp_path / "whole", configs)
    assert whole.wait(timeout=600) == 0, whole.stdout.read()[-3000:]

    out = tmp_path / "interrupted"
    run = sweep(out, configs)
    deadline = time.monotonic() + 300
    while len(list((out / "trials").glob("*/checkpoint_*"))) < 2:           # the first trial is under way
        assert run.poll() is None and time.monotonic() < deadline, run.stdout.read()[-3000:]
        time.sleep(0.2)
    run.send_signal(signal.SIGINT)                                           # Ctrl-C
    run.wait(timeout=120)
    assert not (out / "curves.csv").exists() or curves(out) != curves(tmp_path / "whole")
    # the options not given are the comparison's own (its comparison.json)
    restored = subprocess.Popen([sys.executable, "-m", "uav_morl.cli", "sweep", "--configs", *map(str, configs),
                                 "--no-planner", "--quiet", "--out", str(out), "--restore"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert restored.wait(timeout=600) == 0, restored.stdout.read()[-3000:]
    assert curves(out) == curves(tmp_path / "whole")
    for run in ("tiny-a", "tiny-b"):                         # the runs' own metrics files: each evaluation once
        rows = list(csv.DictReader(open(out / "runs" / run / "seed0" / "metrics.csv")))
        assert [int(r["step"]) for r in rows] == list(range(200, 801, 200)), run
    assert [r[:3] for r in curves(out)] == [(name, "0", str(step)) for name in ("tiny-a", "tiny-b")
                                            for step in range(200, 801, 200)]
    table = (out / "table.md").read_text()
    assert "| tiny | 1 | 800 |" in table and "Naive (reference)" in table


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
    specs = [TrialSpec(learner=name, seed=0, steps=240, placements=1, scenario_file=str(DEFAULT_SCENARIO_FILE),
                       runs_dir=str(tmp_path / "failing" / "runs"), config_file=str(path), eval_every=120)
             for name, path in (("tiny", good), ("broken", broken))]
    run_trials(specs, tmp_path / "failing", log=lambda *a: None)
    records = {r.spec.name: r for r in read_trials(tmp_path / "failing")}
    assert records["broken seed 0"].state == "failed" and "not valid YAML" in records["broken seed 0"].error
    assert records["tiny seed 0"].state == "finished" and [r["step"] for r in records["tiny seed 0"].rows] == [120, 240]
