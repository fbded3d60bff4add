"""Shared fixtures: the default scenario and its world, built once per test session, and tiny training configs."""

import os
import tempfile

import pytest

# keep the LoS cache of the test run out of the user's home
os.environ.setdefault("UAV_MORL_CACHE", os.path.join(tempfile.gettempdir(), "uav_morl-test-cache"))
# idle OpenMP threads sleep, as under the uav-morl entry (before torch loads OpenMP; uav_morl.learn.arithmetic says why)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from uav_morl.learn.config import TrainConfig  # noqa: E402
from uav_morl.scenario import Scenario  # noqa: E402
from uav_morl.sim.world import world_for  # noqa: E402

#: Two scenarios for 400 steps, one hidden layer of 16, float32 products and eager losses (fast on a CPU without bf16
#: units), schedules that move within the run, one evaluation at the end on one placement.
TINY = dict(name="tiny", total_steps=400, num_envs=2, warmup_steps=100, updates_per_step=0.5, batch_size=16,
            buffer_size=1000, hidden=[16], eval_every=400, eval_placements=1, checkpoint_every=200, threads=1,
            temperature_start=3.0, temperature_end=1.0, temperature_decay_steps=300, entropy_start=0.6,
            entropy_end=0.3, entropy_decay_steps=300, precision="float32", compile_losses=False)


@pytest.fixture(scope="session")
def scenario() -> Scenario:
    return Scenario.load()


@pytest.fixture(scope="session")
def world(scenario):
    return world_for(scenario)


@pytest.fixture(scope="session")
def tiny_config():
    """``tiny_config(**overrides)``: the tiny training config (:data:`TINY`) with ``overrides``."""
    def make(**overrides) -> TrainConfig:
        return TrainConfig(**{**TINY, **overrides})
    return make


# --- tiers ---------------------------------------------------------------------------------------------------------
# `pytest -m fast` is what a developer runs on every change; `graph` (node graphs and bags, several processes),
# `learning` (tests that train) and `artifact` (the shipped policy) are the slower tiers; the README's test command
# runs them all. A test or module marks its own tier with `pytest.mark.<tier>`, or is placed here by path; every
# test without a tier is `fast`.
SLOW_TIERS = ("graph", "learning", "artifact")
TIER_OF_PATH = {
    "test_graph_dds.py": "graph",
    "test_graph_rclpy.py": "graph",
    "test_bags.py": "graph",
    "test_replay.py": "graph",
    "test_cli.py::test_demo_flies_four_missions_over_the_graph_and_writes_bags_rerun_and_pictures": "graph",
    "test_baselines.py": "learning",
    "test_baseline_state.py": "learning",
    "test_compare.py": "learning",
    "test_compare_restore.py": "learning",
    "test_mosac_recovers_front.py": "learning",
    "test_mosac_losses.py::test_compiled_losses_give_the_update_of_the_eager_ones": "learning",
    "test_trainer.py": "learning",
    "test_selection.py": "learning",
    "test_averaging.py": "learning",
    "test_cli_learn.py": "learning",
    "test_shipped_policy.py": "artifact",
    "test_shipped_generalist.py": "artifact",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = item.nodeid.split("/")[-1]
        if not any(item.get_closest_marker(tier) for tier in SLOW_TIERS):
            tier = next((t for prefix, t in TIER_OF_PATH.items() if path == prefix or path.startswith(prefix + "::")
                         or path.startswith(prefix + "[")), None)
            item.add_marker(getattr(pytest.mark, tier) if tier else pytest.mark.fast)
