"""``uav-morl compare`` refuses a bad request on one line, before anything starts or is written: an unknown learner,
a budget or a seed out of range, a seed list that does not parse, a cluster that does not answer, a restore of a
folder that holds no comparison or another one."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from uav_morl import UserError
from uav_morl.drivers.compare import compare

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("kwargs, match", [
    ({"algorithms": ["dqn"]}, "unknown learner 'dqn'"),
    ({"steps": 0}, "steps must be a positive integer, got 0"),
    ({"seeds": []}, "at least one seed"),
    ({"seeds": [-1]}, "seed is an integer in 0..999997, got -1"),
    ({"seconds": float("nan")}, "seconds must be a positive number of seconds, got nan"),
    ({"address": "127.0.0.1:1"}, "no Ray cluster answers at 127.0.0.1:1"),
    ({"address": "nowhere"}, "--address must be host:port"),
    ({"restore": True}, "no comparison.json there"),
])
def test_compare_refuses_bad_requests_before_starting_anything(tmp_path, world, kwargs, match):
    args = dict(algorithms=["mosac-tau"], steps=100, seeds=[0], eval_every=50, placements=1)
    out = tmp_path / "out"
    with pytest.raises(UserError, match=match):
        compare(world, **{**args, **kwargs}, out=out, params_dir=ROOT / "params", log=lambda *a: None)
    assert not out.exists()                          # nothing written
    assert "ray" not in sys.modules or not sys.modules["ray"].is_initialized()     # nothing started


def test_a_restore_of_another_comparison_is_refused_naming_what_differs(tmp_path, world):
    out = tmp_path / "out"
    out.mkdir()
    (out / "comparison.json").write_text(json.dumps({"seeds": [0, 1], "steps": 100}))
    with pytest.raises(UserError, match=r"holds another comparison: .*is .* there, .* asked"):
        compare(world, ["envelope"], 100, [0], 50, 1, out, ROOT / "params", restore=True, log=lambda *a: None)


@pytest.mark.parametrize("seeds, message", [("0-x", "seeds as 3, 0,1,2 or 0-2"), ("3-1", "got '3-1'")])
def test_the_command_line_refuses_a_seed_list_that_does_not_parse(seeds, message):
    done = subprocess.run([sys.executable, "-m", "uav_morl.cli", "compare", "--seeds", seeds], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("trial", ["envelope", "envelope:x", ":1"])
def test_the_command_line_refuses_a_rerun_that_names_no_trial(trial):
    done = subprocess.run([sys.executable, "-m", "uav_morl.cli", "compare", "--rerun", trial], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and "a trial as LEARNER:SEED" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.learning                                # starts Ray: the comparison's tier
def test_a_local_ray_gets_the_cores_this_process_may_use_and_no_more():
    """Ray on this machine counts the cores the process may run on (its affinity, as `taskset -c 0` sets it), so a
    comparison restored there runs one trial a core: a trial retried after an error is not run beside the next."""
    script = ("import os, ray\n"
              "os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})\n"
              "from uav_morl.drivers.tuning import start_ray\n"
              "start_ray(None)\n"
              "print('cpus', ray.cluster_resources()['CPU'])\n"
              "ray.shutdown()\n"
              "start_ray(None, cpus=3)\n"
              "print('cpus', ray.cluster_resources()['CPU'])\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=180,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr[-2000:]
    assert [line for line in done.stdout.splitlines() if line.startswith("cpus")] == ["cpus 1.0", "cpus 3.0"]


@pytest.mark.learning                                # starts Ray: the comparison's tier
def test_an_experiment_that_ray_gives_up_is_one_line_naming_the_way_on(tmp_path, monkeypatch, capsys):
    """Tune ends an experiment when Ray's memory monitor kills a trial's worker: the command says so in one line,
    with the way on (--restore), and exits 1, without a traceback."""
    from ray import tune

    from uav_morl import cli

    def killed(self):
        raise RuntimeError("Caught unexpected exception: 1 worker(s) were killed due to the node running low on "
                           "memory.\nMemory on the node was 22.44GB used / 23.54GB limit (0.953273)")
    monkeypatch.setattr(tune.Tuner, "fit", killed)
    try:
        code = cli.main(["compare", "--algorithms", "envelope", "--steps", "100", "--placements", "1", "--quiet",
                         "--out", str(tmp_path / "out")])
    finally:
        import ray
        ray.shutdown()
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert "Ray stopped the experiment in" in err and "running low on memory" in err and "--restore" in err
