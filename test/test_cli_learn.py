"""``uav-morl train`` and ``uav-morl evaluate`` end to end on a tiny budget."""

import json

import yaml

from uav_morl.cli import main


def test_train_then_evaluate(tmp_path, scenario, tiny_config, capsys):
    config = tmp_path / "tiny.yaml"
    body = tiny_config(scenario=str(scenario.base_dir) + "/scenario.yaml", total_steps=300, updates_per_step=0.25,
                       eval_every=300, checkpoint_every=300).parameters()
    config.write_text(yaml.safe_dump({"mosac_trainer": {"ros__parameters": body}}))
    out = tmp_path / "run"
    assert main(["train", "--config", str(config), "--out", str(out), "--quiet"]) == 0
    assert (out / "policy.pt").exists() and (out / "trainer_state.pt").exists()
    rows = (out / "metrics.csv").read_text().splitlines()
    assert rows[0].startswith("step,updates") and len(rows) == 2
    assert (out / "curves.png").read_bytes()[:4] == b"\x89PNG"           # the learning curves, redrawn per evaluation
    # a finished run is not silently re-run; extending it resumes
    assert main(["train", "--config", str(config), "--out", str(out), "--quiet", "--total-steps", "400"]) == 0
    assert "resuming" in capsys.readouterr().out

    assert main(["evaluate", "--checkpoint", str(out / "policy.pt"), "--out", str(tmp_path / "eval"),
                 "--placements", "2"]) == 0
    text = capsys.readouterr().out
    assert "hypervolume" in text and "Naive" in text
    result = json.loads((tmp_path / "eval" / "evaluation.json").read_text())
    assert {"tiny (greedy)", "tiny (stochastic)", "Naive"} <= set(result["reports"])
    assert [t["preference"] for t in result["trajectories"]] == [[0.0, 1.0], [0.8, 0.2], [1.0, 0.0]]
    for name in ("front.csv", "front.png", "trajectories.png"):
        assert (tmp_path / "eval" / name).stat().st_size > 500
    assert len((tmp_path / "eval" / "front.csv").read_text().splitlines()) == 1 + 101 * 2 + 7


def test_a_training_stopped_by_ctrl_c_says_so_in_one_line_and_the_same_command_continues(tmp_path, scenario,
                                                                                       tiny_config):
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    config = tmp_path / "tiny.yaml"
    body = tiny_config(scenario=str(scenario.base_dir) + "/scenario.yaml", total_steps=10**6, updates_per_step=0.25,
                       eval_every=10**6, checkpoint_every=200).parameters()
    config.write_text(yaml.safe_dump({"mosac_trainer": {"ros__parameters": body}}))
    out = tmp_path / "run"
    command = [sys.executable, "-m", "uav_morl.cli", "train", "--config", str(config), "--out", str(out), "--quiet"]
    # as from a terminal: under a job started with & SIGINT is ignored, and an ignored signal is inherited (a
    # handled one is reset to the default at exec)
    ignored = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        run = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, "PYTHONPATH": str(root)})
    finally:
        signal.signal(signal.SIGINT, ignored)
    deadline = time.monotonic() + 120
    while not (out / "trainer_state.pt").exists():                  # its first checkpoint is written
        assert run.poll() is None and time.monotonic() < deadline, run.stderr.read()[-2000:]
        time.sleep(0.1)
    time.sleep(0.5)
    run.send_signal(signal.SIGINT)
    printed, err = run.communicate(timeout=60)
    assert run.returncode == 130 and "Traceback" not in err, err[-2000:]
    assert err.strip().splitlines()[-1] == ("uav-morl train: interrupted; the same command continues from its last "
                                            "checkpoint")
    import torch
    reached = int(torch.load(out / "trainer_state.pt", weights_only=True)["progress"]["step"])
    assert reached >= 200 and f"stopped at step {reached:,}; its state is saved" in printed
    env = {**os.environ, "PYTHONPATH": str(root)}
    short = subprocess.run(command + ["--total-steps", str(reached)], capture_output=True, text=True, timeout=300,
                           env=env)                        # a budget the run has already spent: one line, exit 2
    assert short.returncode == 2 and "Traceback" not in short.stderr and len(short.stderr.strip().splitlines()) == 1
    assert f"the run is already at step {reached:,}; pass a larger --total-steps" in short.stderr
    again = subprocess.run(command + ["--total-steps", str(reached + 200)], capture_output=True, text=True,
                           timeout=300, env=env)
    assert again.returncode == 0 and "resuming" in again.stdout, again.stderr[-2000:]
