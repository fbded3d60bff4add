"""The shipped policy (params/policies/mosac_tau): it loads against the default scenario, and the evaluation
committed beside it is what the policy does — re-running the greedy evaluation gives the same numbers."""

import json
from pathlib import Path

import numpy as np
import pytest

from uav_morl.evaluation.fronts import evaluate_preference_policy
from uav_morl.references.naive import evaluate_naive
from uav_morl.learn.policy import MosacPolicy

SHIPPED = Path(__file__).resolve().parent.parent / "params" / "policies" / "mosac_tau"


@pytest.fixture(scope="module")
def shipped(world):
    """The shipped policy, greedy, and its evaluations and Naive's by placement set, each computed once."""
    policy = MosacPolicy.load(SHIPPED / "policy.pt", world.scenario, greedy=True)
    fronts: dict[tuple[str, int, int], object] = {}

    def front(who: str, placements: int, base: int):
        if (who, placements, base) not in fronts:
            fronts[who, placements, base] = (
                evaluate_naive(world, placements=placements, seed_base=base) if who == "naive" else
                evaluate_preference_policy(world, policy.act_batch, "greedy", placements=placements, seed_base=base))
        return fronts[who, placements, base]
    return policy, front


def test_shipped_files_are_there():
    for name in ("policy.pt", "config.yaml", "metrics.csv", "evaluation.json", "front.csv", "front.png",
                 "trajectories.png"):
        assert (SHIPPED / name).stat().st_size > 100, name


def test_committed_evaluation_is_reproduced(shipped):
    """The evaluation committed beside the shipped policy is what it does."""
    committed = json.loads((SHIPPED / "evaluation.json").read_text())
    _, front = shipped
    placements = committed["placements"]
    base = committed["seed_base"]
    greedy = front("policy", placements, base)
    name = next(k for k in committed["reports"] if k.endswith("(greedy)"))
    assert np.allclose(greedy.returns, committed["reports"][name]["returns"], atol=1e-9)
    assert greedy.metrics["hypervolume"] == pytest.approx(committed["reports"][name]["metrics"]["hypervolume"])
    naive = front("naive", placements, base)
    assert np.allclose(naive.returns, committed["reports"]["Naive"]["returns"], atol=1e-9)


def test_shipped_policy_meets_the_targets_on_the_held_out_placements(shipped):
    """The shipped policy's targets on the 20 held-out placements it is reported on (seeds 2e6+; its selection
    used the 50 validation placements at 1e6+ only, docs/results/selection_1m/): ≥ 95 % of the data at w = (1, 0)
    (96.2 %), ≤ 34 battery units at w = (0, 1), and a greedy front that covers every Naive point."""
    policy, front = shipped
    assert policy.meta["averaged"]["first_step"] == 700_000 and policy.meta["averaged"]["snapshots"] == 16
    greedy, naive = front("policy", 20, 2_000_000), front("naive", 20, 2_000_000)
    data_end, battery_end = greedy.ends()
    assert data_end >= 0.95 and battery_end <= 34.0, (data_end, battery_end)
    points = greedy.front()
    assert all((points >= point).all(axis=1).any() for point in naive.returns)


def test_shipped_policy_against_naive_on_placements_no_evaluation_used(shipped):
    """Quality, on 5 placements that neither checkpoint selection nor the committed evaluation saw (seeds 3e6+).

    What the shipped policy (MOSAC-τ that learns from the planner's demonstrations, 1M steps, the average of its
    snapshots in [700K, 1M]) achieves of the targets, checked so that a regression fails: at
    w = (0, 1) it flies home for ≤ 34 battery units (the shortest path costs 32); its greedy front dominates every
    Naive point (N = 0..K: some front point collects at least as much for no more battery), and its hypervolume
    clearly beats Naive's. At w = (1, 0) it collects ≥ 95 % of the data (96.7 % here). Five placements are 30
    devices: one more device missed is 3.3 points."""
    _, front = shipped
    greedy, naive = front("policy", 5, 3_000_000), front("naive", 5, 3_000_000)
    assert greedy.battery[0] <= 34.0
    data_end, _ = greedy.ends()
    assert data_end >= 0.95, data_end
    points = greedy.front()
    for n, point in enumerate(naive.returns):          # (data fraction, −battery fraction) for N = 0..K
        assert (points >= point).all(axis=1).any(), (n, point)
    assert greedy.metrics["hypervolume"] >= naive.metrics["hypervolume"] + 0.05
