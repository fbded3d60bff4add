"""``uav-morl launch``: the graph's nodes as separate processes, on rclpy or over Cyclone DDS, without ``ros2 launch``.

Each node runs ``python -m uav_morl.runtime.main <node> --runtime <rclpy|dds>`` with the parameter file and any
overrides; a graph may mix runtimes node by node (they meet on the wire: same topics, types and QoS). The
environment carries ``ROS_DOMAIN_ID`` and the discovery settings (:mod:`.discovery`; loopback only unless the user
set a range, a peer list or ``CYCLONEDDS_URI``). The launcher waits for the simulator to finish its missions,
then stops the other nodes. A node that exits with an error before then (one that could not start: a bad
parameter, say) stops the graph, and the launcher names it. Ctrl-C (SIGINT) or SIGTERM stops them all: SIGINT
first, SIGTERM after ``grace`` seconds, SIGKILL as the last resort.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from uav_morl.nodes.params import DEFAULT_MISSION_FILE
from uav_morl.runtime.discovery import DiscoveryError, configure_cyclone, graph_environment
from uav_morl.runtime.main import chosen_runtime

NODES = ("device_node", "scheduler_node", "policy_node", "sim_node")


class Graph:
    """The node processes of one graph; a context manager that always stops them.

    ``runtime`` is ``rclpy``, ``dds`` or ``auto`` (rclpy when it can be imported) for every node, or a mapping
    ``{node: runtime}`` whose missing nodes run on ``default_runtime``."""

    def __init__(self, params: str | Path = DEFAULT_MISSION_FILE, overrides: dict[str, dict] | None = None,
                 domain: int | None = None, nodes: tuple[str, ...] = NODES, stderr=None, grace: float = 5.0,
                 runtime: str | dict[str, str] = "dds", default_runtime: str = "dds"):
        self.params = str(params)
        self.overrides = overrides or {}
        configure_cyclone()
        self.env = graph_environment(os.environ)
        if domain is not None:
            self.env["ROS_DOMAIN_ID"] = str(domain)
        self.env.setdefault("OMP_NUM_THREADS", "1")
        self.nodes = nodes
        self.stderr = stderr
        self.grace = grace
        if isinstance(runtime, str):
            runtime = {n: runtime for n in ("sim_node", "device_node", "scheduler_node", "policy_node",
                                            "recorder_node", "rerun_node")}
        self.runtimes = {n: chosen_runtime(runtime.get(n, default_runtime)) for n in nodes}
        self.procs: dict[str, subprocess.Popen] = {}

    def command(self, node: str) -> list[str]:
        cmd = [sys.executable, "-m", "uav_morl.runtime.main", node, "--runtime", self.runtimes.get(node, "dds"),
               "--params", self.params]
        for key, value in self.overrides.get(node, {}).items():
            cmd += ["-p", f"{key}:={_yaml(value)}"]
        return cmd

    def start(self, node: str | None = None) -> "Graph":
        for name in ([node] if node else self.nodes):
            self.procs[name] = subprocess.Popen(self.command(name), env=self.env, stderr=self.stderr,
                                                stdout=self.stderr)
        return self

    def kill(self, node: str) -> None:
        proc = self.procs[node]
        proc.kill()
        proc.wait()

    def wait(self, node: str = "sim_node", timeout: float | None = None) -> int:
        return self.procs[node].wait(timeout=timeout)

    def failed(self) -> dict[str, int]:
        """Nodes that have exited with an error status (a node stopped by a signal is not one)."""
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None and p.returncode > 0}

    def stop(self) -> dict[str, int]:
        live = {n: p for n, p in self.procs.items() if p.poll() is None}
        for p in live.values():
            p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + self.grace
        for p in live.values():
            try:
                p.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                p.terminate()
                try:
                    p.wait(timeout=2)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        return {n: p.returncode for n, p in self.procs.items()}

    def __enter__(self) -> "Graph":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def _yaml(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_yaml(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def launch(params: str | Path, overrides: dict[str, dict], nodes: tuple[str, ...] | None = None,
           runtime: str = "auto") -> int:
    """Run a graph until the simulator is done, a node fails, or Ctrl-C; returns the simulator's exit status, or
    the failed node's."""
    try:
        graph = Graph(params, overrides, nodes=nodes or NODES, runtime=runtime)
    except DiscoveryError as err:                 # a bad ROS_DOMAIN_ID or range: before any node starts
        print(f"launch: cannot start: {err}", file=sys.stderr)
        return 2
    stop = {"now": False}

    def on_signal(*_):
        stop["now"] = True
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    failed: dict[str, int] = {}
    try:
        graph.start()
        print(f"launch: {', '.join(f'{n} ({graph.runtimes[n]})' for n in graph.nodes)} on domain "
              f"{graph.env.get('ROS_DOMAIN_ID') or 0}", file=sys.stderr, flush=True)
        while not stop["now"] and graph.procs["sim_node"].poll() is None and not failed:
            failed = graph.failed()
            time.sleep(0.1)
        failed = failed or graph.failed()
    finally:
        codes = graph.stop()
        for s, handler in previous.items():
            signal.signal(s, handler)
    if failed:
        print("launch: " + ", ".join(f"{n} failed (exit {c})" for n, c in failed.items())
              + "; stopped the others", file=sys.stderr, flush=True)
        return next(iter(failed.values()))
    if stop["now"]:
        print("stopped: " + ", ".join(f"{n} exit {c}" for n, c in codes.items()), file=sys.stderr)
    return codes.get("sim_node", 1) or 0
