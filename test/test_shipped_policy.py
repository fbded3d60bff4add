"""The shipped policy (params/policies/mosac_tau): it loads against the default scenario, and the evaluation
committed beside it is what the policy does — re-running the greedy evaluation gives the same numbers."""

import json
from pathlib import Path

import numpy as np
import pytest

from uav_morl.learn.evaluation import evaluate_naive, evaluate_preference_policy
from uav_morl.learn.policy import MosacPolicy

SHIPPED = Path(__file__).resolve().parent.parent / "params" / "policies" / "mosac_tau"


@pytest.fixture(scope="module")
def committed():
    return json.loads((SHIPPED / "evaluation.json").read_text())


def test_shipped_files_are_there():
    for name in ("policy.pt", "config.yaml", "metrics.csv", "evaluation.json", "front.csv", "front.png",
                 "trajectories.png"):
        assert (SHIPPED / name).stat().st_size > 100, name


def test_committed_evaluation_is_reproduced(world, committed):
    policy = MosacPolicy.load(SHIPPED / "policy.pt", world.scenario, greedy=True)
    placements = committed["placements"]
    base = committed["seed_base"]
    greedy = evaluate_preference_policy(world, policy.act_batch, "greedy", placements=placements, seed_base=base)
    name = next(k for k in committed["reports"] if k.endswith("(greedy)"))
    assert np.allclose(greedy.returns, committed["reports"][name]["returns"], atol=1e-9)
    assert greedy.metrics["hypervolume"] == pytest.approx(committed["reports"][name]["metrics"]["hypervolume"])
    naive = evaluate_naive(world, placements=placements, seed_base=base)
    assert np.allclose(naive.returns, committed["reports"]["Naive"]["returns"], atol=1e-9)
