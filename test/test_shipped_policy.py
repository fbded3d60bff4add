"""The shipped policy (params/policies/mosac_tau): it loads against the default scenario, and the evaluation
committed beside it is what the policy does — re-running the greedy evaluation gives the same numbers."""

import json
from pathlib import Path

import numpy as np
import pytest

from uav_morl.learn.evaluation import evaluate_naive, evaluate_preference_policy
from uav_morl.learn.policy import MosacPolicy

SHIPPED = Path(__file__).resolve().parent.parent / "params" / "policies" / "mosac_tau"


def test_shipped_files_are_there():
    for name in ("policy.pt", "config.yaml", "metrics.csv", "evaluation.json", "front.csv", "front.png",
                 "trajectories.png"):
        assert (SHIPPED / name).stat().st_size > 100, name


REPRODUCTIONS = [1, 2, 3, 4, 5, 6]       # seeds 1–2: session 10; 3–6: session 11, the shipped config's own command


@pytest.mark.parametrize("folder", [SHIPPED, *(SHIPPED / "reproduction" / f"seed{s}" for s in REPRODUCTIONS)],
                         ids=["shipped", *(f"seed{s}" for s in REPRODUCTIONS)])
def test_committed_evaluation_is_reproduced(world, folder):
    """The evaluations committed beside the shipped policy and beside its reproductions (seeds 1 to 6) are what they
    do."""
    committed = json.loads((folder / "evaluation.json").read_text())
    policy = MosacPolicy.load(folder / "policy.pt", world.scenario, greedy=True)
    placements = committed["placements"]
    base = committed["seed_base"]
    greedy = evaluate_preference_policy(world, policy.act_batch, "greedy", placements=placements, seed_base=base)
    name = next(k for k in committed["reports"] if k.endswith("(greedy)"))
    assert np.allclose(greedy.returns, committed["reports"][name]["returns"], atol=1e-9)
    assert greedy.metrics["hypervolume"] == pytest.approx(committed["reports"][name]["metrics"]["hypervolume"])
    naive = evaluate_naive(world, placements=placements, seed_base=base)
    assert np.allclose(naive.returns, committed["reports"]["Naive"]["returns"], atol=1e-9)


def test_shipped_policy_against_naive_on_placements_no_evaluation_used(world):
    """Quality, on 5 placements that neither checkpoint selection nor the committed evaluation saw (seeds 3e6+).

    What the shipped policy (session 10: MOSAC-τ that learns from the planner's demonstrations, averaged actor)
    achieves of issue 3's targets, checked so that a regression fails: at w = (0, 1) it flies home for ≤ 34
    battery units (the shortest path costs 32); its greedy front dominates every Naive point (N = 0..K: some
    front point collects at least as much for no more battery), and its hypervolume clearly beats Naive's. At
    w = (1, 0) it collects ≥ 90 % of the data (93.8 % here; sessions 4–9's policy 78.5 %): a guard on what was
    reached, not the issue's 95 %, which it does not reach (README, "Where the learner stands")."""
    policy = MosacPolicy.load(SHIPPED / "policy.pt", world.scenario, greedy=True)
    greedy = evaluate_preference_policy(world, policy.act_batch, "greedy", placements=5, seed_base=3_000_000)
    naive = evaluate_naive(world, placements=5, seed_base=3_000_000)
    assert greedy.battery[0] <= 34.0
    data_end, _ = greedy.ends()
    assert data_end >= 0.90, data_end
    front = greedy.front()
    for n, point in enumerate(naive.returns):          # (data fraction, −battery fraction) for N = 0..K
        assert (front >= point).all(axis=1).any(), (n, point)
    assert greedy.metrics["hypervolume"] >= naive.metrics["hypervolume"] + 0.05
