"""The command line under user error: one line naming what is wrong and what is allowed, exit status 2, no partial
output; a bug keeps its traceback."""

import os
import subprocess
import sys

import pytest
import torch

from graph_support import unique_domain
from uav_morl.cli import main
from uav_morl.scenario import PARAMS_DIR

SHIPPED = PARAMS_DIR / "policies" / "mosac_tau" / "policy.pt"


def one_line_error(capsys, argv, *fragments):
    """``main(argv)`` exits 2 with one line on stderr holding every fragment, and no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"uav-morl {argv[0]}") and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    return err


def scenario_with(tmp_path, text: str):
    path = tmp_path / "scenario.yaml"
    path.write_text(f"/**:\n  ros__parameters:\n    city_file: {PARAMS_DIR / 'city.npz'}\n{text}")
    return path


def checkpoint_with(tmp_path, change) -> str:
    payload = torch.load(SHIPPED, weights_only=True)
    change(payload)
    path = tmp_path / "changed.pt"
    torch.save(payload, path)
    return str(path)


@pytest.mark.parametrize("case", ["bad parameter file", "checkpoint for another scenario", "metadata missing a key",
                                  "tensors of the wrong shape", "not a checkpoint"])
def test_a_user_error_in_collect_is_one_line_exit_2_and_no_file(tmp_path, capsys, case):
    """Today each of these is a traceback (and the checkpoint ones leave nothing of use either)."""
    out = tmp_path / "out"
    argv = ["collect", "--episodes", "1", "--out", str(out)]
    if case == "bad parameter file":
        argv += ["--params", str(scenario_with(tmp_path, "    max_steps: 1e12\n"))]
        fragments = ("'max_steps'", "[1, 10000]")
    elif case == "checkpoint for another scenario":
        argv += ["--policy", str(SHIPPED), "--params", str(scenario_with(tmp_path, "    initial_data: 2000.0\n"))]
        fragments = ("trained for another scenario", "initial_data = 3000.0 in the checkpoint, 2000.0")
    elif case == "metadata missing a key":
        argv += ["--policy", checkpoint_with(tmp_path, lambda p: p["meta"].pop("hidden"))]
        fragments = ("lacks 'hidden'", "a policy checkpoint has format, num_devices")
    elif case == "tensors of the wrong shape":
        def shrink(payload):
            name = next(k for k, v in payload["actor"].items() if v.ndim == 2)
            payload["actor"][name] = payload["actor"][name][:, :-1]
        argv += ["--policy", checkpoint_with(tmp_path, shrink)]
        fragments = ("tensors do not fit the network its metadata describes", "size mismatch")
    else:
        (tmp_path / "text.pt").write_text("not a checkpoint")
        argv += ["--policy", str(tmp_path / "text.pt")]
        fragments = ("not a readable uav_morl checkpoint",)
    one_line_error(capsys, argv, *fragments)
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("options, fragment", [
    (["--preference", "nan", "1"], "argument --preference: a finite number ≥ 0"),
    (["--preference", "1", "-1"], "argument --preference: a finite number ≥ 0"),
    (["--preference", "0", "0"], "with a positive sum, got 0 0"),
    (["--temperature", "0"], "argument --temperature: a finite number > 0"),
    (["--episodes", "0"], "argument --episodes: an integer in 1.."),
    (["--num-envs", "-3"], "argument --num-envs: an integer in 1..4,096"),
])
def test_collect_options_are_validated_like_the_topic(tmp_path, capsys, options, fragment):
    """Today ``--preference nan 1`` and ``1 -1`` are flown and recorded, ``--temperature 0`` crashes in torch,
    ``--episodes 0`` writes an empty bag with exit 0."""
    out = tmp_path / "out"
    argv = ["collect", "--out", str(out)] + (["--episodes", "1"] if "--episodes" not in options else []) + options
    one_line_error(capsys, argv, fragment)
    assert not out.exists() or not any(out.iterdir())


def test_replay_of_a_missing_bag_leaves_no_recording(tmp_path, capsys):
    """Today it leaves an 80 KB .rrd behind."""
    one_line_error(capsys, ["replay", str(tmp_path / "missing.mcap")], "bag not found")
    assert list(tmp_path.iterdir()) == []


def test_replay_of_a_bag_that_is_no_bag_leaves_no_recording(tmp_path, capsys):
    (tmp_path / "text.mcap").write_text("hello")
    one_line_error(capsys, ["replay", str(tmp_path / "text.mcap")], "damaged at byte 0", "MCAP magic")
    assert list(tmp_path.iterdir()) == [tmp_path / "text.mcap"]


@pytest.mark.parametrize("variable, value, fragment", [
    ("ROS_DOMAIN_ID", "300", "ROS_DOMAIN_ID must be an integer in 0..232, got '300'"),
    ("ROS_DOMAIN_ID", "seven", "ROS_DOMAIN_ID must be an integer in 0..232, got 'seven'"),
    ("CYCLONEDDS_URI", "file:///nowhere/cyclonedds.xml", "CYCLONEDDS_URI names '/nowhere/cyclonedds.xml', which is not a file"),
])
@pytest.mark.parametrize("command", [["preference", "0.5", "0.5"], ["topics", "list"], ["launch"]])
def test_a_bad_dds_environment_is_one_line_before_anything_starts(monkeypatch, capsys, variable, value, fragment,
                                                                  command):
    monkeypatch.setenv(variable, value)
    one_line_error(capsys, command, fragment)


def test_a_bad_dds_environment_is_one_line_in_a_real_process_too():
    """No line of Cyclone's own either: the file is checked before Cyclone reads the variable."""
    env = {**os.environ, "CYCLONEDDS_URI": "/nowhere/cyclonedds.xml", "ROS_DOMAIN_ID": str(unique_domain())}
    done = subprocess.run([sys.executable, "-m", "uav_morl.cli", "preference", "0.5", "0.5"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "CYCLONEDDS_URI" in done.stderr, done.stderr


def test_launch_refuses_a_bad_node_parameter_before_starting_any_node(tmp_path, capsys):
    path = tmp_path / "mission.yaml"
    path.write_text((PARAMS_DIR / "mission.yaml").read_text().replace("[device_node, scheduler_node, policy_node]",
                                                                      "policy_node"))
    path.with_name("scenario.yaml").write_text((PARAMS_DIR / "scenario.yaml").read_text().replace(
        "city_file: city.npz", f"city_file: {PARAMS_DIR / 'city.npz'}"))
    one_line_error(capsys, ["launch", "--params", str(path)], "sim_node: parameter 'wait_for' must be a list")


def test_a_bug_keeps_its_traceback_and_leaves_no_partial_bag(tmp_path, monkeypatch):
    """A behaviour that fails mid-collection is not a user error: it raises; the bag half written is removed."""
    import uav_morl.drivers.collect as collect_module
    calls = {"n": 0}
    real = collect_module.behaviour

    def failing(*args, **kwargs):
        act = real(*args, **kwargs)

        def step(obs, mask, w):
            calls["n"] += 1
            if calls["n"] > 300:
                raise RuntimeError("a bug in the behaviour")
            return act(obs, mask, w)
        return step
    monkeypatch.setattr(collect_module, "behaviour", failing)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="a bug in the behaviour"):
        main(["collect", "--episodes", "50", "--num-envs", "1", "--out", str(out)])
    assert calls["n"] > 300 and list(out.iterdir()) == []
