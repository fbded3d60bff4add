"""Scenario parameters: the ROS 2 parameter file format and validation naming key and value."""

import pytest

from uav_morl.ros_params import ParameterFileError, node_parameters
from uav_morl.scenario import Scenario, ScenarioError


def test_default_file_is_the_paper_scenario(scenario):
    assert scenario == Scenario(base_dir=scenario.base_dir)
    assert scenario.lattice_shape == (31, 41)
    assert scenario.shortest_path_cost == 32
    assert scenario.total_data == 18000


@pytest.mark.parametrize("key, value, fragment", [
    ("battery_capacity", 0.0, "'battery_capacity' must be > 0, got 0.0"),
    ("battery_capacity", -5, "'battery_capacity' must be > 0, got -5"),
    ("num_devices", 0, "'num_devices' must be a positive integer, got 0"),
    ("num_devices", 2.5, "'num_devices' must be a positive integer, got 2.5"),
    ("initial_data", 0.0, "'initial_data' must be > 0, got 0.0"),
    ("start", [130.0, 200.0], "'start' = (130.0, 200.0) is off the 20.0 m lattice"),
    ("destination", [520.0, 900.0], "'destination' = (520.0, 900.0) lies outside the area"),
    ("start", [-20.0, 200.0], "'start' = (-20.0, 200.0) lies outside the area"),
    ("start", [1.0], "'start' must be a pair of numbers, got [1.0]"),
    ("altitude", float("nan"), "'altitude' must be finite numbers, got nan"),
    ("battery_capacity", 20.0, "'battery_capacity' = 20.0 cannot reach the destination"),
    ("start", [520.0, 440.0], "'start' and 'destination' coincide"),
])
def test_invalid_values_fail_naming_key_and_value(key, value, fragment):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_mapping({key: value})
    assert fragment in str(err.value)


def test_unknown_key_is_refused():
    with pytest.raises(ScenarioError, match="unknown scenario parameter 'batery_capacity' \\(value 100\\)"):
        Scenario.from_mapping({"batery_capacity": 100})


def test_parameter_file_sections(tmp_path):
    path = tmp_path / "mission.yaml"
    path.write_text("/**:\n  ros__parameters:\n    num_devices: 4\n    initial_data: 10.0\n"
                    "harvest_sim:\n  ros__parameters:\n    num_devices: 3\n"
                    "policy_node:\n  ros__parameters:\n    checkpoint: x.pt\n")
    assert node_parameters(path, "harvest_sim") == {"num_devices": 3, "initial_data": 10.0}
    assert node_parameters(path, "/policy_node")["checkpoint"] == "x.pt"
    s = Scenario.load(path)
    assert (s.num_devices, s.initial_data, s.total_data) == (3, 10.0, 30.0)
    assert s.city_path == tmp_path / "city.npz"


def test_bad_files_are_reported(tmp_path):
    with pytest.raises(ParameterFileError, match="not found"):
        node_parameters(tmp_path / "missing.yaml", "x")
    path = tmp_path / "bad.yaml"
    path.write_text("harvest_sim:\n  num_devices: 3\n")
    with pytest.raises(ParameterFileError, match="'harvest_sim' has no 'ros__parameters'"):
        node_parameters(path, "harvest_sim")
    path.write_text("a: [1, 2\n")
    with pytest.raises(ParameterFileError, match="not valid YAML"):
        node_parameters(path, "harvest_sim")
    path.write_text("!!python/object/apply:os.system ['true']\n")
    with pytest.raises(ParameterFileError):
        node_parameters(path, "harvest_sim")


def test_fingerprint_tracks_parameters(scenario):
    assert scenario.fingerprint() == Scenario.load().fingerprint()
    assert scenario.fingerprint() != scenario.replace(initial_data=2999.0).fingerprint()
