"""The rclpy runtime: the same node logic under ROS 2 Jazzy (``ros2 run uav_morl sim_node``).

Deliberately thin. Messages cross as CDR bytes: subscriptions are ``raw=True`` and publishers are handed the
bytes of the :mod:`msg_adapters` IdlStruct — byte-identical to rclpy's own serialisation (checked against the
Jazzy typestore in the tests) — so no field-by-field conversion exists to drift. Parameters are declared from the
node's parameter dataclass, so ``--ros-args --params-file params/mission.yaml`` and ``-p key:=value`` work as
usual; relative paths resolve against the installed ``share/uav_morl/params``.
"""

import dataclasses
import importlib
import traceback

from msg_adapters.conversions import MalformedMessage
from uav_morl.nodes.factory import build_node
from uav_morl.nodes.params import PARAMS
from msg_adapters.topics import TOPICS, reader_depth, writer_depth


def ros_message_class(idl_type: type):
    """``geometry_msgs::msg::dds_::PoseStamped_`` → ``geometry_msgs.msg.PoseStamped``."""
    package, kind, _, name = idl_type.__idl_typename__.split("::")
    return getattr(importlib.import_module(f"{package}.{kind}"), name.rstrip("_"))


def run_with_rclpy(name: str, argv: list[str]) -> int:
    import rclpy
    from rclpy.node import Node as RosNode
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


    rclpy.init(args=[name] + argv)
    ros = RosNode(name)
    cls = PARAMS[name]
    values = {}
    for f in dataclasses.fields(cls):
        if f.name in ("node", "base_dir"):
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        values[f.name] = ros.declare_parameter(f.name, default).value
    try:
        from ament_index_python.packages import get_package_share_directory
        base = f"{get_package_share_directory('uav_morl')}/params"
    except Exception:
        from uav_morl.scenario import PARAMS_DIR
        base = str(PARAMS_DIR)
    node = build_node(name, cls(node=name, base_dir=base, **values))

    def qos(topic, depth):                  # the DDS runtime's rule (msg_adapters.topics), in rclpy's terms
        latched = TOPICS[topic].latched
        return QoSProfile(history=HistoryPolicy.KEEP_ALL if depth is None else HistoryPolicy.KEEP_LAST,
                          depth=depth or 1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    publishers = {t: ros.create_publisher(ros_message_class(TOPICS[t].type), t, qos(t, writer_depth(t)))
                  for t in node.publishes}

    class Port:
        def publish(self, topic, msg):
            publishers[topic].publish(msg.serialize())

        def matched(self, topic):
            return publishers[topic].get_subscription_count()

        def log(self, level, text):
            getattr(ros.get_logger(), {"warn": "warning"}.get(level, level))(text)

    def deliver(topic, handler):
        cls = TOPICS[topic].type

        def callback(data: bytes):
            try:
                handler(bytes(data) if node.raw else cls.deserialize(bytes(data)))
            except MalformedMessage:
                pass                        # refused: the node counted and logged it
            except Exception:               # a bug: say so, keep the node alive (as the DDS runtime does)
                ros.get_logger().error(f"handler of {topic} failed:\n{traceback.format_exc()}")
            wake()
        return callback

    for topic, handler in node.subscriptions().items():
        ros.create_subscription(ros_message_class(TOPICS[topic].type), topic, deliver(topic, handler),
                                qos(topic, reader_depth(topic, node.lossless)), raw=True)
    import time
    state = {"next": 0.0}
    now = time.monotonic                    # timeouts are wall-clock, as in the DDS runtime

    def wake():                             # after every message, and whenever the node asked to be ticked
        t = now()
        state["next"] = t + max(node.tick(t), 0.0)

    node.start(Port())
    ros.create_timer(0.002, lambda: wake() if now() >= state["next"] else None)
    try:
        while rclpy.ok() and not node.finished:
            rclpy.spin_once(ros, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        node.close()
        ros.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
