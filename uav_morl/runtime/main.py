"""Entry points of the four nodes (``sim_node``, ``device_node``, ``scheduler_node``, ``policy_node``).

``ros2 run uav_morl sim_node`` (rclpy, parameters from ``--ros-args --params-file``) or, without ROS,
``sim_node --params params/mission.yaml -p seed:=7`` over Cyclone DDS. The runtime is rclpy when it can be
imported, Cyclone DDS otherwise; ``--runtime dds|rclpy`` overrides.
"""

import argparse
import signal
import sys
from pathlib import Path

import yaml

from uav_morl.nodes.factory import build_node
from uav_morl.nodes.params import DEFAULT_MISSION_FILE, load_node_params


def rclpy_available() -> bool:
    try:
        import rclpy  # noqa: F401
    except ImportError:
        return False
    return True


def parse_overrides(items: list[str]) -> dict:
    """``key:=value`` pairs (ROS 2's syntax); values are YAML (``seed:=7``, ``preference:=[0.8,0.2]``)."""
    out = {}
    for item in items:
        if ":=" not in item:
            raise SystemExit(f"parameter override {item!r} must read key:=value")
        key, value = item.split(":=", 1)
        out[key.strip()] = yaml.safe_load(value)
    return out


def run_node(name: str, argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if name == "policy_node":               # one decision at a time: more torch threads would only add latency
        import torch
        torch.set_num_threads(1)
    if "--ros-args" in argv:                              # ros2 run / ros2 launch: rclpy owns the arguments
        from uav_morl.runtime.ros import run_with_rclpy
        return run_with_rclpy(name, argv)
    parser = argparse.ArgumentParser(prog=name, description=f"the uav_morl {name}")
    parser.add_argument("--params", default=str(DEFAULT_MISSION_FILE), help="ROS 2 parameter file")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="KEY:=VALUE",
                        help="override a parameter (repeatable)")
    parser.add_argument("--runtime", choices=("auto", "dds", "rclpy"), default="auto")
    args = parser.parse_args(argv)
    runtime = args.runtime
    if runtime == "auto":
        runtime = "rclpy" if rclpy_available() else "dds"
    if runtime == "rclpy":
        from uav_morl.runtime.ros import run_with_rclpy
        return run_with_rclpy(name, ["--ros-args", "--params-file", args.params]
                              + [x for kv in args.param for x in ("-p", kv)])
    params = load_node_params(name, Path(args.params), parse_overrides(args.param))
    node = build_node(name, params)
    from uav_morl.runtime.dds import DdsRuntime
    rt = DdsRuntime(node)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: rt.stop())
    rt.spin()
    if name == "sim_node":
        for r in node.results:
            rt.log("info", f"mission {r['mission']} (seed {r['seed']}): {r['data']:.0f} data units, "
                           f"{r['battery_used']:g} battery units, {r['steps']} slots, "
                           f"{'arrived' if r['arrived'] else 'NOT arrived'}")
        rt.log("info", "counters: " + ", ".join(f"{k} {v}" for k, v in node.counters.items()))
    return 0


def sim_node() -> int:
    return run_node("sim_node")


def device_node() -> int:
    return run_node("device_node")


def scheduler_node() -> int:
    return run_node("scheduler_node")


def policy_node() -> int:
    return run_node("policy_node")


def recorder_node() -> int:
    return run_node("recorder_node")


if __name__ == "__main__":
    sys.exit(run_node(sys.argv[1], sys.argv[2:]))
