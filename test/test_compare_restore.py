"""``uav-morl sweep`` interrupted with Ctrl-C and restored ends as the uninterrupted sweep does: the same
evaluations at the same steps with the same indicators, each run's metrics file holding each evaluation once."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from test_compare import write_config
from uav_morl.drivers.compare import compare

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module", autouse=True)
def ray_stopped_after():
    """The uninterrupted sweep runs in this process, on Ray started here; it stops with the module."""
    yield
    import ray
    ray.shutdown()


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


def test_an_interrupted_sweep_restored_ends_as_an_uninterrupted_one(tmp_path, tiny_config, world):
    configs = [write_config(tmp_path / "tiny_a.yaml", tiny_config, total_steps=800),
               write_config(tmp_path / "tiny_b.yaml", tiny_config, total_steps=800, hidden=[8])]
    # the uninterrupted sweep in this process (what `uav-morl sweep` runs)
    compare(world, [str(c) for c in configs], steps=800, seeds=[0], eval_every=200, placements=1,
            out=tmp_path / "whole", params_dir=ROOT / "params", planner=False, log=lambda *a: None,
            show_progress=False)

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


