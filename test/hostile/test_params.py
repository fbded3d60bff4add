"""Parameter files that are huge, recursive, repetitive or absurd; a city file that is not a city; a LoS cache that
was replaced; a city named by another path."""

import re

import numpy as np
import pytest

from hostile.support import allocations
from uav_morl.nodes.params import NodeParameterError, load_node_params
from uav_morl.ros_params import ParameterFileError, node_parameters
from uav_morl.scenario import PARAMS_DIR, Scenario, ScenarioError

SHIPPED = PARAMS_DIR / "policies" / "mosac_tau" / "policy.pt"


def scenario_file(tmp_path, body: str, name="scenario.yaml"):
    path = tmp_path / name
    path.write_text("/**:\n  ros__parameters:\n" + body)
    return path


def test_a_huge_parameter_file_is_refused_unread(tmp_path):
    """A 35 MB file is refused by its size, unread (reading it took 208 s): the refusal allocates a fraction of it."""
    path = tmp_path / "huge.yaml"
    with open(path, "w") as fh:
        fh.write("/**:\n  ros__parameters:\n    start: [")
        fh.write("1.0, " * 7_000_000)
        fh.write("1.0]\n")
    assert path.stat().st_size > 35e6
    with allocations() as peak, pytest.raises(ParameterFileError, match=r"over 65,536 bytes"):
        Scenario.load(path)
    assert peak() < 1 << 20, f"{peak():,} bytes allocated"


def test_a_yaml_alias_bomb_is_refused_without_expanding_it(tmp_path):
    """1.3 KB that expand to 10^10 strings are refused unexpanded (the unknown-key error once formatted the expanded
    value with !r and exhausted memory)."""
    lines = ['    a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"    a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 10)]
    path = scenario_file(tmp_path, "\n".join(lines) + "\n")
    assert path.stat().st_size < 1400
    with allocations() as peak, pytest.raises(ParameterFileError,
                                              match=r"YAML aliases \(\*name\) are not accepted .*\(line \d+"):
        Scenario.load(path)
    assert peak() < 1 << 20, f"{peak():,} bytes allocated"


def test_a_key_given_twice_is_refused_not_last_wins(tmp_path):
    path = scenario_file(tmp_path, "    num_devices: 6\n    num_devices: 8\n")
    with pytest.raises(ParameterFileError, match=r"key 'num_devices' is given twice in one mapping \(line 4"):
        Scenario.load(path)
    path.write_text("sim_node:\n  ros__parameters:\n    seed: 1\n/sim_node:\n  ros__parameters:\n    seed: 2\n")
    with pytest.raises(ParameterFileError, match="given twice"):
        node_parameters(path, "sim_node")


@pytest.mark.parametrize("key, value, fragment", [
    ("start", "[abc, 200]", "'start' must be a pair of numbers, got ['abc', 200]"),
    ("max_steps", "1e12", "'max_steps' = 1000000000000.0 lies outside [1, 10000] slots"),
    ("max_steps", "2.5", "'max_steps' must be a positive integer, got 2.5"),
    ("hover_cost", "1000", "'hover_cost' = 1000 lies outside [0, 100] battery units"),
    ("move_cost", "0", "'move_cost' must be > 0, got 0"),
    ("noise_power_dbm", "1e308", "'noise_power_dbm' = 1e+308 lies outside [-200, 30] dBm"),
    ("transmit_power_dbm", ".inf", "'transmit_power_dbm' must be finite numbers, got inf"),
    ("num_devices", "1000", "'num_devices' = 1000 lies outside [1, 64] devices"),
    ("area_x", "1e9", "'area_x' = 1000000000.0 lies outside [0, 5000] m"),
    ("step_length", "0.01", "'step_length' = 0.01 makes a lattice of 60001 x 80001 points"),
    ("path_loss_exponent", "[0.1, 3.0]", "'path_loss_exponent' = (0.1, 3.0) lies outside [1, 10]"),
    ("shadowing_variance_db2", "[-1.0, 5.0]", "'shadowing_variance_db2' = (-1.0, 5.0) lies outside [0, 100]"),
    ("slot", "true", "'slot' must be a number, got True"),
    ("city_file", "42", "'city_file' must be a path (a non-empty string), got 42"),
    ("initial_data", "'3000'", "'initial_data' must be a number, got '3000'"),
])
def test_every_scenario_value_is_type_and_range_checked_naming_the_key(tmp_path, key, value, fragment):
    path = scenario_file(tmp_path, f"    {key}: {value}\n")
    with allocations() as peak, pytest.raises(ScenarioError) as err:
        Scenario.load(path)
    assert fragment in str(err.value)
    assert peak() < 8 << 20, f"{peak():,} bytes allocated"    # nothing is built for a refused value


@pytest.mark.parametrize("node, key, value, fragment", [
    ("sim_node", "wait_for", "policy_node", "'wait_for' must be a list"),
    ("sim_node", "wait_for", "[policy node]", "'wait_for' must be a list"),
    ("sim_node", "command_timeout", "fast", "'command_timeout' must be a number, got 'fast'"),
    ("sim_node", "settle", ".nan", "'settle' must lie in [0, 600], got nan"),
    ("sim_node", "seed", "-1", "'seed' must lie in [0, "),
    ("sim_node", "missions", "1.5", "'missions' must be an integer, got 1.5"),
    ("sim_node", "rate_hz", "1e9", "'rate_hz' must lie in (0, 1000]"),
    ("sim_node", "rate_hz", "0", "'rate_hz' must lie in (0, 1000], got 0"),
    ("sim_node", "settle", "1000", "'settle' must lie in [0, 600], got 1000"),
    ("sim_node", "status_every", "0", "'status_every' must lie in [1, "),
    ("policy_node", "naive_devices", "1000", "'naive_devices' must lie in [1, 64]"),
    ("policy_node", "preference", "'0.5'", "'preference' must be a list of numbers"),
    ("policy_node", "preference", "[true, 1]", "'preference' must be a list of numbers"),
    ("policy_node", "policy", "3", "'policy' must be a string, got 3"),
    ("recorder_node", "topics", "/uav/pose", "'topics' must be a list of strings"),
    ("recorder_node", "chunk_size", "10", "'chunk_size' must lie in [1024, 1073741824]"),
    ("rerun_node", "save", "[x]", "'save' must be a string"),
    ("device_node", "scenario", "{}", "'scenario' must be a string"),
])
def test_every_node_value_is_type_and_range_checked_naming_node_and_key(tmp_path, node, key, value, fragment):
    path = tmp_path / "mission.yaml"
    path.write_text(f"{node}:\n  ros__parameters:\n    {key}: {value}\n")
    with pytest.raises(NodeParameterError) as err:
        load_node_params(node, path)
    assert str(err.value).startswith(f"{node}: parameter {key!r}") and fragment in str(err.value)


@pytest.mark.parametrize("where", ["a value", "an unknown key's value", "an unknown node parameter's value"])
def test_errors_quote_no_more_than_a_short_prefix_of_a_value(tmp_path, where):
    """Today an error formats the whole value (a 50 000-character string, a list of 20 000 numbers)."""
    long = "x" * 50_000
    body = {"a value": f"    city_file: [{long}]\n", "an unknown key's value": f"    batery: {long}\n",
            "an unknown node parameter's value": f"    sed: [{', '.join(['1'] * 20_000)}]\n"}[where]
    path = scenario_file(tmp_path, body)
    with pytest.raises((ScenarioError, NodeParameterError)) as err:
        Scenario.load(path) if "node" not in where else load_node_params("sim_node", path)
    text = str(err.value)
    assert text.count("x") <= 70 and text.count("1, ") <= 10 and len(text) < 400 + len(str(path)), text


def test_the_physical_ranges_are_documented_beside_each_key():
    from uav_morl.scenario import RANGES
    lines = {line.split(":")[0].strip(): line for line in (PARAMS_DIR / "scenario.yaml").read_text().splitlines()
             if line.startswith("    ")}
    for key in RANGES:
        comment = lines[key].partition("#")[2]
        assert re.search(r"\d", comment), f"{key}: no range beside it in params/scenario.yaml"


def test_a_city_file_that_is_not_a_city_says_so(tmp_path):
    """Today NumPy's message speaks of pickled data."""
    from uav_morl.sim.city import City, CityFileError
    text = tmp_path / "notes.txt"
    text.write_text("a shopping list\n")
    np.savez(tmp_path / "other.npz", weights=np.zeros(3))
    for path, why in ((text, "not an .npz archive"), (tmp_path / "other.npz", "lacks heights, cell, seed, version")):
        with pytest.raises(CityFileError) as err:
            City.load(path)
        assert "is not a city file" in str(err.value) and why in str(err.value) and "pickle" not in str(err.value)
        s = Scenario.load(scenario_file(tmp_path, f"    city_file: {path}\n", name=f"{path.stem}.yaml"))
        with pytest.raises(ScenarioError, match="not a city file"):
            s.fingerprint()


def test_a_los_cache_replaced_by_zeros_of_the_right_shape_is_not_used(tmp_path, monkeypatch, world):
    """Today it is used silently (every link NLoS: missions went from 162 to 400 slots)."""
    from uav_morl.sim.city import City
    from uav_morl.sim.line_of_sight import compute_los_table, los_table
    monkeypatch.setenv("UAV_MORL_CACHE", str(tmp_path))
    small = City(heights=world.city.heights[:60, :60].copy())
    truth = compute_los_table(small, 60.0, (16, 16), 20.0)
    assert np.array_equal(los_table(small, 60.0, (16, 16), 20.0), truth) and truth.any()
    (cache,) = tmp_path.glob("los-*.npy")
    stored = np.load(cache)
    np.save(cache, np.zeros_like(stored))
    assert np.array_equal(los_table(small, 60.0, (16, 16), 20.0), truth)
    np.save(cache, np.packbits(np.zeros_like(truth), axis=1))          # a bare table of the right shape
    assert np.array_equal(los_table(small, 60.0, (16, 16), 20.0), truth)
    np.save(cache, np.load(cache)[:-5])                                  # cut short
    assert np.array_equal(los_table(small, 60.0, (16, 16), 20.0), truth)


def test_the_shipped_policy_loads_with_the_default_scenario_and_the_city_spelled_absolute():
    """Today ``city_file`` written as an absolute path to the same city.npz is refused by the checkpoint check.
    The shipped checkpoint carries the path-based fingerprint of before: it is still accepted."""
    from uav_morl.learn import checkpoint
    from uav_morl.learn.policy import MosacPolicy
    default = Scenario.load()
    absolute = default.replace(city_file=str((PARAMS_DIR / "city.npz").resolve()))
    for scenario in (default, absolute):
        MosacPolicy.load(SHIPPED, scenario)
    assert default.fingerprint() == absolute.fingerprint()                        # by the city's data
    meta = checkpoint.policy_metadata(absolute, [8], "MOSAC", 0)                  # a checkpoint made today
    checkpoint.check_compatible(meta, default)
    with pytest.raises(checkpoint.CheckpointMismatch, match="initial_data"):
        MosacPolicy.load(SHIPPED, default.replace(initial_data=2000.0))


def test_another_city_with_the_same_file_name_is_refused(tmp_path):
    from uav_morl.learn import checkpoint
    from uav_morl.sim.city import City
    City.generate(7).save(tmp_path / "city.npz")
    other = Scenario.load().replace(city_file=str(tmp_path / "city.npz"))
    meta = checkpoint.load(SHIPPED)["meta"]
    with pytest.raises(checkpoint.CheckpointMismatch, match="the city differs"):
        checkpoint.check_compatible(meta, other)
