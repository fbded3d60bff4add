"""Entry points of the nodes (``sim_node``, ``device_node``, ``scheduler_node``, ``policy_node``, ``recorder_node``,
``rerun_node``).

``ros2 run uav_morl sim_node --ros-args --params-file params/mission.yaml -p seed:=7`` (rclpy) or, without ROS,
``sim_node --params params/mission.yaml -p seed:=7`` over Cyclone DDS. The runtime is rclpy when it can be
imported, Cyclone DDS otherwise; ``--runtime dds|rclpy`` overrides. Either runtime logs the same lines (ROS 2's
console format), the same report when the node stops, and exits 0 when the node is finished or stopped by Ctrl-C
or SIGTERM; a node that cannot start (a parameter of the wrong type or out of range, an unknown node or
parameter, a bad ``ROS_DOMAIN_ID`` or ``ROS_AUTOMATIC_DISCOVERY_RANGE``) says why on one line and exits 2.
"""

import argparse
import os
import signal
import sys
from pathlib import Path

import yaml

from uav_morl.nodes.params import DEFAULT_MISSION_FILE, NodeParameterError, load_node_params, params_class
from uav_morl.ros_params import ParameterFileError
from uav_morl.runtime.discovery import DiscoveryError, discovery_range, domain_id

CANNOT_START = 2
RUNTIMES = ("auto", "dds", "rclpy")


def rclpy_available() -> bool:
    try:
        import rclpy  # noqa: F401
    except ImportError:
        return False
    return True


def chosen_runtime(runtime: str) -> str:
    """``auto``: rclpy when it can be imported, else Cyclone DDS."""
    if runtime == "auto":
        return "rclpy" if rclpy_available() else "dds"
    return runtime


def parse_overrides(items: list[str]) -> dict:
    """``key:=value`` pairs (ROS 2's syntax); values are YAML (``seed:=7``, ``preference:=[0.8,0.2]``)."""
    out = {}
    for item in items:
        if ":=" not in item:
            raise NodeParameterError(f"parameter override {item!r} must read key:=value")
        key, value = item.split(":=", 1)
        out[key.strip()] = yaml.safe_load(value)
    return out


def run_node(name: str, argv: list[str] | None = None) -> int:
    try:
        return _run_node(name, list(sys.argv[1:] if argv is None else argv))
    except KeyboardInterrupt:         # Ctrl-C before the runtime took the signals over (still importing): quietly
        return 0


def _run_node(name: str, argv: list[str]) -> int:
    if name == "policy_node":
        # one decision at a time: more torch threads would only add latency. Said to torch through the environment,
        # read when (and if) the torch backend loads it: an ONNX policy node never imports torch
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        # and one observation at a time: the observation and mask kernels run as plain Python (26 µs a decision
        # here, against 2.6 µs compiled), which spares the node numba's compiler and cache loads (0.5 s of start-up).
        # Only where numba is not loaded yet (the node's own process): numba reads it again when it compiles, and a
        # process that has compiled kernels (a test calling this entry) would then fail to compile the next one
        if "numba" not in sys.modules:
            os.environ.setdefault("NUMBA_DISABLE_JIT", "1")
    try:
        params_class(name)
        domain_id(), discovery_range()               # refused here, before any middleware reads them
        if "--ros-args" in argv:                      # ros2 run / ros2 launch: rclpy owns the arguments
            return _rclpy(name, argv)
        parser = argparse.ArgumentParser(prog=name, description=f"the uav_morl {name}")
        parser.add_argument("--params", default=str(DEFAULT_MISSION_FILE), help="ROS 2 parameter file")
        parser.add_argument("-p", "--param", action="append", default=[], metavar="KEY:=VALUE",
                            help="override a parameter (repeatable)")
        parser.add_argument("--runtime", choices=RUNTIMES, default="auto")
        args = parser.parse_args(argv)
        if chosen_runtime(args.runtime) == "rclpy":
            # node:key:=value, not key:=value: a bare override is a /** entry, and rcl lets the node's own section
            # of the parameter file take precedence over it (over DDS, -p wins: so it does here)
            return _rclpy(name, ["--ros-args", "--params-file", args.params]
                          + [x for kv in args.param for x in ("-p", f"{name}:{kv}")])
        return _dds(name, load_node_params(name, Path(args.params), parse_overrides(args.param)))
    except (NodeParameterError, ParameterFileError, DiscoveryError, FileNotFoundError) as err:
        why = str(err).removeprefix(f"{name}: ")
        print(f"[ERROR] [{name or 'uav_morl'}]: cannot start: {why}", file=sys.stderr, flush=True)
        return CANNOT_START


def _rclpy(name: str, argv: list[str]) -> int:
    from uav_morl.runtime.ros import run_with_rclpy
    return run_with_rclpy(name, argv)


def _dds(name: str, params) -> int:
    from uav_morl.nodes.factory import build_node
    from uav_morl.runtime.dds import DdsRuntime
    node = build_node(name, params)
    try:                              # a Ctrl-C while the participant is made still closes the node (a bag's footer)
        rt = DdsRuntime(node)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: rt.stop())
    except BaseException:
        node.close()
        raise
    rt.spin()
    for line in node.report():
        rt.log("info", line)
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


def rerun_node() -> int:
    return run_node("rerun_node")


if __name__ == "__main__":
    sys.exit(run_node(sys.argv[1] if len(sys.argv) > 1 else "", sys.argv[2:]))
