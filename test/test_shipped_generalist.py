"""The shipped generalist (params/policies/mosac_tau_generalist): it serves any scenario of its family and refuses
others naming the parameter, and the evaluations committed beside it are what the policy does — the default
scenario's on fresh placements, and a scenario of the table across the family, re-run, give the same numbers."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from uav_morl.drivers.across_scenarios import across, scenarios
from uav_morl.evaluation.fronts import evaluate_preference_policy
from uav_morl.learn.checkpoint import CheckpointMismatch
from uav_morl.learn.policy import MosacPolicy
from uav_morl.references.naive import evaluate_naive

SHIPPED = Path(__file__).resolve().parent.parent / "params" / "policies" / "mosac_tau_generalist"


def test_shipped_files_are_there():
    for name in ("policy.pt", "config.yaml", "metrics.csv", "curves.png", "evaluation.json", "front.png",
                 "across.csv", "across.md", "across.png", "across.json", "choice.json", "COMMAND"):
        assert (SHIPPED / name).stat().st_size > 100, name


@pytest.mark.parametrize("change", [dict(num_devices=1), dict(num_devices=10), dict(num_devices=16),
                                    dict(battery_capacity=70.0), dict(battery_capacity=150.0),
                                    dict(start=(0.0, 0.0), destination=(300.0, 400.0))])
def test_it_serves_scenarios_of_its_family(scenario, change):
    member = scenario.replace(**change)
    policy = MosacPolicy.load(SHIPPED / "policy.pt", member)
    from uav_morl.sim.world import world_for
    report = evaluate_preference_policy(world_for(member), policy.act_batch, "g", placements=1, seed_base=5_100_000)
    assert report.arrived.min() == 1.0 and report.metrics["hypervolume"] > 0.0


@pytest.mark.parametrize("change, named", [(dict(num_devices=17), "'num_devices' = 17"),
                                           (dict(battery_capacity=200.0), "'battery_capacity' = 200"),
                                           (dict(start=(20.0, 20.0)), "'start' = [20.0, 20.0]"),
                                           (dict(hover_cost=0.7), "'hover_cost' = 0.7")])
def test_it_refuses_a_scenario_outside_its_family_naming_the_parameter(scenario, change, named):
    with pytest.raises(CheckpointMismatch, match="family of scenarios without this one") as err:
        MosacPolicy.load(SHIPPED / "policy.pt", scenario.replace(**change))
    assert named in str(err.value) and "\n" not in str(err.value)


def test_its_committed_evaluation_on_the_default_scenario_is_reproduced(world):
    committed = json.loads((SHIPPED / "evaluation.json").read_text())
    policy = MosacPolicy.load(SHIPPED / "policy.pt", world.scenario, greedy=True)
    greedy = evaluate_preference_policy(world, policy.act_batch, "g", placements=committed["placements"],
                                        seed_base=committed["seed_base"])
    name = next(k for k in committed["reports"] if k.endswith("(greedy)"))
    assert np.allclose(greedy.returns, committed["reports"][name]["returns"], atol=1e-9)
    assert greedy.metrics["hypervolume"] == pytest.approx(committed["reports"][name]["metrics"]["hypervolume"])
    naive = evaluate_naive(world, placements=committed["placements"], seed_base=committed["seed_base"])
    assert np.allclose(naive.returns, committed["reports"]["Naive"]["returns"], atol=1e-9)


def test_a_committed_row_of_the_table_across_the_family_is_reproduced(scenario):
    committed = [r for r in csv.DictReader(open(SHIPPED / "across.csv")) if r["axis"] == "K" and float(r["value"]) == 3.0]
    assert {r["learner"] for r in committed} == {"generalist", "Naive"}
    seed_base = json.loads((SHIPPED / "across.json").read_text())["seed_base"]
    rows, _ = across({"generalist": SHIPPED / "policy.pt"}, scenarios(scenario, ks=(3,), city_seeds=(), batteries=()),
                     placements=int(committed[0]["placements"]), seed_base=seed_base, log=lambda *a: None)
    by = {r.learner: r for r in rows}
    for c in committed:
        mine = by[c["learner"]]
        for key in ("hv_ratio", "hv_ratio_std", "data_end", "planner_data_end", "mean_front_hv_ratio"):
            assert getattr(mine, key) == pytest.approx(float(c[key]), abs=1e-9), (c["learner"], key)
