"""Under rclpy as over Cyclone DDS, no sample stops a node: the rclpy runtime decodes each sample inside its
per-sample guard, refuses and counts what does not decode and what is over ``MAX_SAMPLE_BYTES``, and the counts
reach ``/mission/status``. A raw rclpy publisher of the test's own writes the bad bytes (:mod:`hostile.probe`)."""

import os
import time

import pytest

from hostile import probe as p
from msg_adapters.topics import MAX_SAMPLE_BYTES
from graph_support import unique_domain
from ros_support import require

DOMAIN = unique_domain()


@pytest.mark.parametrize("executor_kind", ["events", "single"])
def test_an_rclpy_node_refuses_undecodable_and_oversized_samples_counts_them_and_handles_good_ones(executor_kind,
                                                                                                   monkeypatch):
    rclpy = require("rclpy")
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from diagnostic_msgs.msg import DiagnosticArray
    from uav_morl.nodes.factory import build_node
    from uav_morl.nodes.params import DEFAULT_MISSION_FILE, load_node_params, params_class
    from msg_adapters.topics import TOPICS
    from uav_morl.runtime.ros import RclpyRuntime, make_executor, ros_message_class

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init(args=["scheduler_node"], domain_id=DOMAIN)
    try:
        ros = rclpy.create_node("scheduler_node")
        node = build_node("scheduler_node", load_node_params("scheduler_node", DEFAULT_MISSION_FILE, {}))
        runtime = RclpyRuntime(ros, node, params_class("scheduler_node"))
        probe = rclpy.create_node("probe")
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        writer = probe.create_publisher(ros_message_class(TOPICS["/channel/snr"].type), "/channel/snr", qos)
        statuses = []
        probe.create_subscription(DiagnosticArray, "/mission/status", statuses.append,
                                  QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL), raw=True)
        monkeypatch.setenv("UAV_MORL_EXECUTOR", executor_kind)
        executor = make_executor()              # the nodes' own
        executor.add_node(ros)
        executor.add_node(probe)
        node.start(runtime)
        runtime._tick()

        def spin_until(condition, timeout):
            end = time.monotonic() + timeout
            while time.monotonic() < end and not condition():
                executor.spin_once(timeout_sec=0.05)
            return condition()

        assert spin_until(lambda: writer.get_subscription_count() > 0, 10.0)
        hostile = p.hostile("/channel/snr")
        for cdr in hostile.values():
            writer.publish(cdr)
        oversized = p.device_array([20.0] * (MAX_SAMPLE_BYTES // 4 + 10), 3)
        writer.publish(oversized)
        writer.publish(p.device_array([20.0] * 6, 3))          # a good one after them: still handled

        def refused():
            return node.counters.get("undecodable", 0) + node.counters.get("malformed", 0)
        assert spin_until(lambda: refused() >= 3 and node.counters.get("oversized", 0) == 1, 10.0), node.counters
        assert spin_until(lambda: node.arrived_ns is not None, 5.0), "the good sample was not handled"
        assert abs(node.arrived_ns - time.time_ns()) < 60e9
        # the first refusal's status at once, the later counts within REFUSAL_STATUS_SECONDS
        assert spin_until(lambda: any(b"undecodable" in bytes(s) and b"oversized" in bytes(s) for s in statuses),
                          5.0), "the refusal counts never reached /mission/status"
    finally:
        rclpy.try_shutdown()
