"""Shared fixtures: the default scenario and its world, built once per test session."""

import os
import tempfile

import pytest

# keep the LoS cache of the test run out of the user's home
os.environ.setdefault("UAV_MORL_CACHE", os.path.join(tempfile.gettempdir(), "uav_morl-test-cache"))

from uav_morl.scenario import Scenario  # noqa: E402
from uav_morl.sim.world import world_for  # noqa: E402


@pytest.fixture(scope="session")
def scenario() -> Scenario:
    return Scenario.load()


@pytest.fixture(scope="session")
def world(scenario):
    return world_for(scenario)
