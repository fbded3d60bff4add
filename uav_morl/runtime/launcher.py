"""``uav-morl launch``: the four nodes as separate processes over Cyclone DDS, without ROS.

Each node runs ``python -m uav_morl.runtime.main <node> --runtime dds`` with the parameter file and any overrides;
the environment carries ``ROS_DOMAIN_ID`` and ``CYCLONEDDS_URI`` (loopback-only unless the user set one). The
launcher waits for the simulator to finish its missions, then stops the other nodes; Ctrl-C (SIGINT) or SIGTERM
stops them all: SIGINT first, SIGTERM after ``grace`` seconds, SIGKILL as the last resort.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from uav_morl.nodes.params import DEFAULT_MISSION_FILE
from uav_morl.runtime.dds import configure_environment

NODES = ("device_node", "scheduler_node", "policy_node", "sim_node")


class Graph:
    """The node processes of one graph; a context manager that always stops them."""

    def __init__(self, params: str | Path = DEFAULT_MISSION_FILE, overrides: dict[str, dict] | None = None,
                 domain: int | None = None, nodes: tuple[str, ...] = NODES, stderr=None, grace: float = 5.0):
        self.params = str(params)
        self.overrides = overrides or {}
        self.env = dict(os.environ)
        configure_environment()
        self.env.setdefault("CYCLONEDDS_URI", os.environ["CYCLONEDDS_URI"])
        if domain is not None:
            self.env["ROS_DOMAIN_ID"] = str(domain)
        self.env.setdefault("OMP_NUM_THREADS", "1")
        self.nodes = nodes
        self.stderr = stderr
        self.grace = grace
        self.procs: dict[str, subprocess.Popen] = {}

    def command(self, node: str) -> list[str]:
        cmd = [sys.executable, "-m", "uav_morl.runtime.main", node, "--runtime", "dds", "--params", self.params]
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
    return str(value)


def launch(params: str | Path, overrides: dict[str, dict], nodes: tuple[str, ...] | None = None) -> int:
    """Run a graph until the simulator is done or Ctrl-C; returns the simulator's exit status."""
    graph = Graph(params, overrides, nodes=nodes or NODES)
    stop = {"now": False}

    def on_signal(*_):
        stop["now"] = True
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        graph.start()
        while not stop["now"] and graph.procs["sim_node"].poll() is None:
            time.sleep(0.1)
    finally:
        codes = graph.stop()
        for s, handler in previous.items():
            signal.signal(s, handler)
    if stop["now"]:
        print("stopped: " + ", ".join(f"{n} exit {c}" for n, c in codes.items()), file=sys.stderr)
    return codes.get("sim_node", 1) or 0
