"""Helpers of the rclpy tests: ROS 2 required where CI runs, domains of their own, the graph on either runtime, a
plain rclpy node of the test's own."""

import importlib
import os
import time

import pytest

from graph_support import unique_domain, wait_until
from msg_adapters import topics as tp
from test_graph_dds import PEERS, GraphUnderTest
from uav_morl.runtime.launcher import Graph

def require(module: str):
    """Import ``module`` (a ROS 2 package); absent, skip — except under CI, whose setup installs the ``ros``
    extra, so that a missing package fails there instead of skipping every ROS test unseen."""
    if os.environ.get("CI"):
        return importlib.import_module(module)
    return pytest.importorskip(module, reason=f"{module} is absent: pip install '.[ros]'")


def ros_domain() -> int:
    """A domain of the test's own (:func:`graph_support.unique_domain`)."""
    return unique_domain()


class RosGraphUnderTest(GraphUnderTest):
    """:class:`test_graph_dds.GraphUnderTest` with its nodes on ``runtime`` (a runtime, or ``{node: runtime}``
    with the others on ``default``)."""

    def __init__(self, domain, runtime="rclpy", default="rclpy", sim=None, policy=None, nodes=None):
        super().__init__(domain, sim=sim, policy=policy, nodes=nodes)
        # grace: rclpy's teardown (Fast DDS's threads) has taken more than the launcher's 5 s + 2 s once, under the
        # suite's four workers on two cores (the scheduler SIGKILLed); a node that hangs still fails after 20 s
        self.graph = Graph(overrides=self.graph.overrides, domain=domain, stderr=self.log, nodes=self.graph.nodes,
                           runtime=runtime, default_runtime=default, grace=20.0)
        # every slot's record, even when this process is not scheduled for a while (keep last 10 lost two of a
        # mission once, on a machine loaded 5 times over)
        self.readers[tp.TRANSITION] = self.dds.reader(tp.TRANSITION, lossless=True)


class PlainRosNode:
    """An rclpy node of the test's own, in its own context, on a domain: the real message classes, nothing of
    this project."""

    def __init__(self, domain: int, name: str = "plain_listener"):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, condition, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return condition()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


__all__ = ["PEERS", "PlainRosNode", "RosGraphUnderTest", "require", "ros_domain", "wait_until"]
