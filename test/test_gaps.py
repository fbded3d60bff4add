"""``uav-morl gaps``: the way home after the last buffer empties is measured against the shortest route from there;
the command reports the data end, the detours and the placements whose front misses a Naive point."""

import json
from pathlib import Path

import pytest

from uav_morl.cli import main
from uav_morl.drivers.gaps import way_home
from uav_morl.references.naive import NaivePolicy
from uav_morl.sim.env import HarvestEnv

SHIPPED = Path(__file__).resolve().parent.parent / "params" / "policies" / "mosac_tau" / "policy.pt"


def test_naive_goes_home_by_the_shortest_route_and_a_policy_that_hovers_first_is_charged_for_it(world):
    env = HarvestEnv(world=world)
    def naive():                                     # a fresh rule a mission (it remembers the devices done)
        return NaivePolicy.for_scenario(world.scenario, world.scenario.num_devices).act

    seed = next(s for s in range(1_000_000, 1_000_050) if way_home(env, naive(), s) is not None)
    straight = way_home(env, naive(), seed)
    assert straight["spent"] == straight["shortest"] and straight["arrived"]
    hovered, rule = {"n": 0}, naive()

    def hover_then_naive(obs, mask):                 # ten hovers (0.5 each) once every buffer is empty
        if not env.remaining_data().any() and hovered["n"] < 10:
            hovered["n"] += 1
            return 0
        return rule(obs, mask)

    late = way_home(env, hover_then_naive, seed)
    assert late["spent"] - late["shortest"] == pytest.approx(10 * world.scenario.hover_cost)


@pytest.mark.artifact
def test_the_command_reports_the_three_gaps_of_the_shipped_policy(tmp_path, capsys):
    out = tmp_path / "gaps.json"
    assert main(["gaps", "--checkpoint", str(SHIPPED), "--placements", "3", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert 0.5 < result["data_end"]["policy"] <= 1.0 and 0.5 < result["data_end"]["planner"] <= 1.0
    home = result["way_home"]["0.8,0.2"]
    assert 0 <= home["detours"] <= home["emptied"] <= 3 and home["most_extra"] >= 0
    assert 0 <= result["naive_points_missed"]["placements"] <= 3
    printed = capsys.readouterr().out
    assert "data at w = (1, 0):" in printed and "placements whose own front misses a Naive point" in printed


@pytest.mark.artifact
def test_with_homing_the_command_reports_no_detour(tmp_path):
    out = tmp_path / "gaps.json"
    assert main(["gaps", "--checkpoint", str(SHIPPED), "--placements", "3", "--homing", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["homing"] is True
    assert all(h["detours"] == 0 and h["most_extra"] == 0 for h in result["way_home"].values())
    assert sum(h["emptied"] for h in result["way_home"].values()) >= 1
