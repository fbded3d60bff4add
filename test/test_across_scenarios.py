"""``uav-morl across``: each scenario of the sweep, each policy where it answers, Naive and the planner on the same
placements; ratios to the planner with their spread; a specialist is left out away from its scenario, naming why."""

import csv
import json
from pathlib import Path

import pytest

from uav_morl.cli import main
from uav_morl.drivers.across_scenarios import across, scenarios

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "params" / "policies" / "mosac_tau" / "policy.pt"
pytestmark = pytest.mark.learning


def test_a_specialist_is_measured_on_its_own_scenario_and_left_out_elsewhere(scenario):
    sweep = scenarios(scenario, ks=(6, 4), city_seeds=(), batteries=(120.0,))
    rows, skipped = across({"specialist": SHIPPED}, sweep, placements=2, log=lambda *a: None)
    by = {(r.axis, r.value, r.learner): r for r in rows}
    own = by[("K", 6.0, "specialist")]
    assert 0.9 < own.hv_ratio < 1.3 and own.placements == 2 and own.hv_ratio_std > 0.0   # it beats the plans on one
    assert 0.5 < own.planner_data_end <= 1.0 and 0.5 < own.data_end <= own.planner_data_end + 0.05
    naive = by[("K", 6.0, "Naive")]
    assert 0.5 < naive.hv_ratio < own.hv_ratio
    assert ("K", 4.0, "specialist") not in by and ("K", 4.0, "Naive") in by
    assert ("battery", 120.0, "specialist") not in by
    assert "K = 6 in the checkpoint, 4 in the scenario" in skipped["specialist at K 4"]
    # the protocol's figure: the front of the returns averaged over both placements, against the planner's so
    # averaged; it is not the mean of the per-placement ratios
    assert 0.8 < own.mean_front_hv_ratio < 1.2 and own.mean_front_hv_ratio != pytest.approx(own.hv_ratio, abs=1e-9)
    assert own.data_ratio == pytest.approx(own.data_end / own.planner_data_end)


def test_on_one_placement_the_mean_front_is_that_placement_s_front(scenario):
    rows, _ = across({"specialist": SHIPPED}, scenarios(scenario, ks=(6,), city_seeds=(), batteries=()),
                     placements=1, seed_base=2_000_007, log=lambda *a: None)
    for r in rows:
        assert r.mean_front_hv_ratio == pytest.approx(r.hv_ratio, rel=1e-12) and r.hv_ratio_std == 0.0


def test_the_command_writes_the_table_and_the_figure(tmp_path):
    out = tmp_path / "across"
    assert main(["across", "--policy", f"specialist={SHIPPED}", "--ks", "6", "--city-seeds", "--batteries",
                 "--placements", "1", "--out", str(out)]) == 0
    rows = list(csv.DictReader(open(out / "across.csv")))
    assert [(r["axis"], r["learner"]) for r in rows] == [("K", "specialist"), ("K", "Naive")]
    assert (out / "across.png").stat().st_size > 10_000 and "| K | 6 | specialist |" in (out / "across.md").read_text()
    ran = json.loads((out / "across.json").read_text())
    assert ran["placements"] == 1 and ran["ks"] == [6] and ran["policies"] == {"specialist": str(SHIPPED)}
    assert float(rows[0]["data_ratio"]) == pytest.approx(float(rows[0]["data_end"]) / float(rows[0]["planner_data_end"]))


def test_a_policy_not_named_name_equals_path_is_refused_in_one_line(tmp_path, capsys):
    assert main(["across", "--policy", str(SHIPPED), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "argument --policy: a policy as NAME=PATH, got" in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_choose_takes_the_best_scoring_policy_that_answers_everywhere_and_refuses_when_none_does(tmp_path, capsys):
    from uav_morl.drivers.across_scenarios import Row, choose, score
    def row(learner, value, hv, data):
        return Row("K", value, learner, hv, 0.0, data, 0.0, 0.9, 3, hv)
    rows = [row("a", 3, 0.9, 0.9), row("a", 6, 1.0, 0.8), row("b", 3, 0.95, 0.9), row("b", 6, 0.95, 0.9),
            row("c", 6, 1.2, 0.9), row("Naive", 3, 0.9, 0.9), row("Naive", 6, 0.9, 0.9)]
    assert score(rows, "b") == pytest.approx(((0.95 + 1.0) / 2 + (0.95 + 1.0) / 2) / 2)
    policies = {"a": SHIPPED, "b": SHIPPED, "c": SHIPPED}
    chosen, scores = choose(tmp_path, rows, policies)
    assert chosen == "b" and set(scores) == {"a", "b"}         # c scores more, but answers only at K = 6
    choice = json.loads((tmp_path / "choice.json").read_text())
    assert choice["left_out"] == ["c"] and choice["chosen"] == "b" and set(choice["scores"]) == {"a", "b"}
    assert (tmp_path / "policy.pt").read_bytes() == SHIPPED.read_bytes()
    out = tmp_path / "none"
    assert main(["across", "--policy", f"specialist={SHIPPED}", "--ks", "6", "4", "--city-seeds", "--batteries",
                 "--placements", "1", "--out", str(out), "--choose"]) == 2
    err = capsys.readouterr().err
    assert "--choose: no policy of specialist answers in every scenario" in err and err.count("\n") == 1
    assert not (out / "policy.pt").exists()
