"""``uav-morl compare``: every algorithm trained at one budget, evaluated by one protocol, tabled and plotted.

The end-to-end run is the CI smoke version of the comparison (a tiny budget, one seed): it checks the pipeline
and the sanity of the figures, not the learners' quality."""

import csv
import dataclasses
import json
from pathlib import Path

import pytest
import yaml

from uav_morl.drivers.compare import budget_config, compare
from uav_morl.learn.config import TRAINER_NODE, TrainConfig

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def fast_params(tmp_path):
    """A params folder holding the shipped MOSAC configs in float32, with eager losses and 2 × 32 networks: every
    code path of the comparison's runs (guided planned missions, self-imitation, the averaged actor), fast on any
    CPU."""
    folder = tmp_path / "params" / "train"
    folder.mkdir(parents=True)
    for path in sorted((ROOT / "params" / "train").glob("*.yaml")):
        fast = dataclasses.replace(TrainConfig.load(path), precision="float32", compile_losses=False, hidden=[32, 32],
                                   batch_size=32)
        (folder / path.name).write_text(yaml.safe_dump({TRAINER_NODE: {"ros__parameters": fast.parameters()}}))
    return folder.parent


def test_budget_config_scales_the_schedules_to_the_budget():
    tau = TrainConfig.load("params/train/mosac_tau.yaml")
    small = budget_config(tau, 50_000, seed=3, eval_every=10_000, placements=2)
    assert (small.total_steps, small.seed, small.eval_every, small.eval_placements) == (50_000, 3, 10_000, 2)
    assert small.temperature_decay_steps == tau.temperature_decay_steps // 10
    assert small.entropy_decay_steps == tau.entropy_decay_steps // 10 and small.warmup_steps == 1_000
    assert (small.temperature_start, small.entropy_start, small.batch_size) == \
        (tau.temperature_start, tau.entropy_start, tau.batch_size)
    assert budget_config(tau, 500_000, 0, 20_000, 5).temperature_decay_steps == tau.temperature_decay_steps


@pytest.mark.parametrize("kwargs, match", [({"algorithms": ["dqn"]}, "unknown algorithm 'dqn'"),
                                           ({"steps": 0}, "steps must be a positive integer, got 0"),
                                           ({"seeds": []}, "at least one seed")])
def test_compare_refuses_bad_arguments(tmp_path, world, kwargs, match):
    args = dict(algorithms=["mosac-tau"], steps=100, seeds=[0], eval_every=50, placements=1)
    with pytest.raises(ValueError, match=match):
        compare(world, **{**args, **kwargs}, out=tmp_path, params_dir="params", log=lambda *a: None)


def test_compare_smoke_trains_every_kind_of_algorithm_and_writes_the_paper_figures(tmp_path, world, fast_params):
    pytest.importorskip("morl_baselines", reason="the comparison needs `pip install .[baselines]` "
                                                  "(scripts/test.sh installs it)")
    algorithms = ["mosac-tau", "mosac-h01", "envelope", "gpi-ls"]
    out = tmp_path / "out"
    summary = compare(world, algorithms, steps=480, seeds=[0], eval_every=240, placements=1, out=out,
                      params_dir=fast_params, log=lambda *a: None, show_progress=False)
    for name in ("curves.csv", "table.csv", "table.md", "fronts.csv", "fig1_learning_curves.png",
                 "fig2_fronts.png", "summary.json"):
        assert (out / name).stat().st_size > 0, name
    curves = list(csv.DictReader(open(out / "curves.csv")))
    for name in algorithms:
        rows = [r for r in curves if r["algorithm"] == name]
        assert [int(r["step"]) for r in rows] == [240, 480], name
        assert 0 < float(rows[0]["train_s"]) < float(rows[1]["train_s"]), name
        for r in rows:
            assert 0.0 <= float(r["greedy_hypervolume"]) <= 1.0 and float(r["greedy_sparsity"]) >= 0.0
            assert -1.0 <= float(r["greedy_eum"]) <= 1.0
    table = {r["key"]: r for r in summary["table"]}
    assert set(algorithms) | {"naive", "planner"} == set(table)
    assert table["planner"]["planner_gap"] == 1.0 and 0.5 < table["naive"]["planner_gap"] < 1.0
    assert table["mosac-tau"]["speed_vs_mosac_tau"] == 1.0
    assert all(table[a]["steps_per_s"] > 0 for a in algorithms)
    assert json.loads((out / "summary.json").read_text())["steps"] == 480
    md = (out / "table.md").read_text()
    assert "| Envelope |" in md and "| GPI-LS |" in md and "| Planner (reference) |" in md
