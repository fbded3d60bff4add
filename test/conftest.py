"""Shared fixtures: the default scenario and its world, built once per test session, and tiny training configs."""

import os
import tempfile

import pytest

# keep the LoS cache of the test run out of the user's home
os.environ.setdefault("UAV_MORL_CACHE", os.path.join(tempfile.gettempdir(), "uav_morl-test-cache"))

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
