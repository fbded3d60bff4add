"""The nodes' parameters apart from any middleware: one declaration gives the checks (under every runtime) and the
ROS 2 descriptors; the policy node takes a preference set while it runs exactly as one from /preference."""

import math

import pytest

from msg_adapters import conversions as cv
from msg_adapters.conversions import MalformedMessage
from uav_morl.nodes.params import NodeParameterError, PARAMS, declared, load_node_params
from uav_morl.nodes.policy_node import PolicyServer
from uav_morl.nodes.sim_node import Simulator


class Bus:
    def __init__(self):
        self.logs, self.published = [], []

    def publish(self, topic, msg):
        self.published.append((topic, msg))

    def log(self, level, text):
        self.logs.append((level, text))


def naive_policy(preference=(0.5, 0.5)):
    node = PolicyServer(load_node_params("policy_node", None, {"policy": "naive", "preference": list(preference)}))
    node.start(Bus())
    return node


def test_a_preference_set_as_a_parameter_is_taken_as_one_from_the_topic():
    node = naive_policy()
    node.set_parameter("preference", [3, 1])
    assert node.preference.tolist() == [0.75, 0.25] and node.preference_source == "parameter"
    topic = naive_policy()
    topic.on_preference(cv.preference_message([3, 1]))
    assert topic.preference.tolist() == node.preference.tolist() and topic.preference_source == "/preference"
    assert node.counters["preferences_accepted"] == topic.counters["preferences_accepted"] == 1


@pytest.mark.parametrize("value, reason", [([math.nan, 1.0], "finite"), ([-1.0, 2.0], "non-negative"),
                                           ([0.2, 0.3, 0.5], "must hold 2 numbers"), ([0.0, 0.0], "positive sum"),
                                           ("abc", "list of numbers"), ([True, False], "list of numbers")])
def test_a_bad_preference_parameter_is_refused_counted_and_logged_as_a_bad_message(value, reason):
    node = naive_policy((0.5, 0.5))
    with pytest.raises(MalformedMessage, match=reason):
        node.set_parameter("preference", value)
    assert node.counters["preferences_refused"] == 1 and reason in node.last_refusal
    assert node.preference.tolist() == [0.5, 0.5]
    assert any(level == "warn" and "refused a preference" in text for level, text in node.bus.logs)


def test_a_read_only_parameter_is_refused_by_the_node_too():
    with pytest.raises(MalformedMessage, match="'greedy' of policy_node cannot change while it runs"):
        naive_policy().set_parameter("greedy", False)


def test_only_the_preference_may_change_while_a_node_runs_and_every_parameter_says_what_it_is():
    settable = {(node, f.name) for node, cls in PARAMS.items() for f in declared(cls) if not f.metadata["read_only"]}
    assert settable == {("policy_node", "preference")}
    assert all(f.metadata["about"] for cls in PARAMS.values() for f in declared(cls))


@pytest.mark.parametrize("node, key, value, why", [
    ("sim_node", "seed", -1, "must lie in [0, 9223372036854775807]"), ("sim_node", "seed", "7", "an integer"),
    ("sim_node", "pace_hz", 2000.0, "must lie in [0, 1000]"), ("sim_node", "wait_for", "policy_node", "list of str"),
    ("sim_node", "repeat_seed", 1, "true or false"), ("policy_node", "naive_devices", 0, "must lie in [1, "),
    ("recorder_node", "nice", 20, "must lie in [0, 19]"), ("sim_node", "scenario", 3, "must be a string")])
def test_a_parameter_of_the_wrong_type_or_out_of_its_range_is_refused_naming_node_key_and_value(node, key, value,
                                                                                               why):
    with pytest.raises(NodeParameterError) as err:
        load_node_params(node, None, {key: value})
    assert str(err.value).startswith(f"{node}: parameter {key!r}") and why in str(err.value)
    assert f"got {value!r}" in str(err.value)


def test_the_descriptors_rclpy_declares():
    pytest.importorskip("rclpy", reason="rclpy is absent: pip install '.[ros]'")
    import typing

    from rcl_interfaces.msg import ParameterType
    from uav_morl.runtime.ros import descriptor
    from uav_morl.nodes.params import PolicyParams, SimParams
    fields = {f.name: f for f in declared(SimParams)}
    hints = typing.get_type_hints(SimParams)
    seed = descriptor(fields["seed"], hints["seed"])
    assert seed.type == ParameterType.PARAMETER_INTEGER and seed.read_only
    assert (seed.integer_range[0].from_value, seed.integer_range[0].step) == (0, 1)
    rate = descriptor(fields["rate_hz"], hints["rate_hz"])
    assert rate.type == ParameterType.PARAMETER_DOUBLE and rate.floating_point_range[0].to_value == 1000.0
    assert rate.additional_constraints == "> 0" and "slots per second" in rate.description
    mode = descriptor(fields["mode"], hints["mode"])
    assert mode.type == ParameterType.PARAMETER_STRING and mode.additional_constraints == "lockstep or realtime"
    assert not mode.integer_range and not mode.floating_point_range
    preference = descriptor({f.name: f for f in declared(PolicyParams)}["preference"], list[float])
    assert preference.type == ParameterType.PARAMETER_DOUBLE_ARRAY and not preference.read_only


def test_the_simulator_reports_each_mission_and_its_counters():
    sim = Simulator(load_node_params("sim_node"))
    sim.results.append({"mission": 0, "seed": 1_000_000, "data": 11109.0, "battery_used": 78.5, "steps": 117,
                        "arrived": True})
    assert sim.report() == ["mission 0 (seed 1000000): 11109 data units, 78.5 battery units, 117 slots, arrived",
                            "counters: slots 0, timeouts 0, refused 0, stale_commands 0, malformed 0, "
                            "missing_collections 0"]
