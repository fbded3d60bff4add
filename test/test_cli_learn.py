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
