"""``uav-morl launch``: the graph's nodes as separate processes, on rclpy or over Cyclone DDS, without ``ros2 launch``.

Each node runs ``python -m uav_morl.runtime.main <node> --runtime <rclpy|dds>`` with the parameter file and any
overrides; a graph may mix runtimes node by node (they meet on the wire: same topics, types and QoS). The
environment carries ``ROS_DOMAIN_ID`` and the discovery settings (:mod:`.discovery`; loopback only unless the user
set a range, a peer list or ``CYCLONEDDS_URI``).

The launcher supervises its children as ``ros2 launch`` does (:meth:`Graph.supervise`):

* the graph is done when the simulator has flown its missions (exit 0); then the others are stopped;
* a node that cannot start (a missing checkpoint, a bad parameter: exit 2) fails the launch at once, named with
  its last line on stderr, whatever its respawn setting: it would fail again the same way;
* a node that dies otherwise is started again where ``respawn`` allows (by default the policy node, which rejoins
  a flying mission: the simulator hovers meanwhile), at most that many times, one log line each; any other death
  stops the graph, named, with a non-zero exit;
* Ctrl-C (SIGINT) or SIGTERM stops them all (SIGINT first, SIGTERM after ``grace`` seconds, SIGKILL as the last
  resort) and the launch exits 128 + the signal's number (130, 143): the missions did not finish;
* the children die with the launcher, even when it is killed outright: each is started with the parent-death
  signal (Linux ``prctl(PR_SET_PDEATHSIG, SIGTERM)``), so SIGKILL of the launcher sends them SIGTERM.
"""

import ctypes
import io
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from uav_morl.nodes.params import DEFAULT_MISSION_FILE
from uav_morl.runtime.discovery import DiscoveryError, configure_cyclone, graph_environment
from uav_morl.runtime.ending import LOSSLESS_DRAIN_SECONDS
from uav_morl.runtime.main import CANNOT_START, chosen_runtime

NODES = ("device_node", "scheduler_node", "policy_node", "sim_node")
RESPAWN = {"policy_node": 3}
"""Restarts allowed per node by default (ROS 2 launch's ``respawn``, with a limit); a node not named: none."""
RESPAWN_DELAY = 0.5
"""Seconds between a node's death and its restart (ROS 2 launch's ``respawn_delay``)."""
PR_SET_PDEATHSIG = 1
LOSSLESS_NODES = ("recorder_node", "rerun_node")
"""The nodes that, asked to stop, first take everything still on its way (:mod:`.ending`): their stop is given
that much longer before SIGTERM. Named, not read from the node classes' ``lossless``: importing a node's module
costs the launcher about half a second (numba, the message types); a test keeps the two the same."""


def _die_with_parent(parent: int):
    """A ``preexec_fn``: in the child, before ``exec``, ask Linux to send SIGTERM when the parent dies (the flag
    survives ``exec``); a parent already gone by then means exit at once. Elsewhere, nothing."""
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):            # not Linux
        return None

    def preexec():
        prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        if os.getppid() != parent:
            os._exit(1)
    return preexec


class _StderrTail(threading.Thread):
    """Forwards a child's stderr line by line to where the graph's output goes, keeping its last line."""

    def __init__(self, pipe, out):
        super().__init__(daemon=True)
        self.pipe, self.out = pipe, out
        self.last = ""

    def run(self):
        for raw in iter(self.pipe.readline, b""):
            line = raw.decode("utf-8", "replace")
            if line.strip():
                self.last = line.strip()
            out = self.out if self.out is not None else sys.stderr
            try:
                if isinstance(out, io.TextIOBase):
                    out.write(line)
                else:
                    out.write(raw)
                out.flush()
            except (ValueError, OSError):        # the destination was closed: keep reading, keep the last line
                pass
        self.pipe.close()


class Graph:
    """The node processes of one graph; a context manager that always stops them.

    ``runtime`` is ``rclpy``, ``dds`` or ``auto`` (rclpy when it can be imported) for every node, or a mapping
    ``{node: runtime}`` whose missing nodes run on ``default_runtime``. ``respawn``: restarts allowed per node
    (default :data:`RESPAWN`), used by :meth:`supervise`."""

    def __init__(self, params: str | Path = DEFAULT_MISSION_FILE, overrides: dict[str, dict] | None = None,
                 domain: int | None = None, nodes: tuple[str, ...] = NODES, stderr=None, grace: float = 5.0,
                 runtime: str | dict[str, str] = "dds", default_runtime: str = "dds",
                 respawn: dict[str, int] | None = None):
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
        self.respawn = dict(RESPAWN if respawn is None else respawn)
        self.procs: dict[str, subprocess.Popen] = {}
        self.tails: dict[str, _StderrTail] = {}
        self.restarts: dict[str, int] = {}

    def command(self, node: str) -> list[str]:
        cmd = [sys.executable, "-m", "uav_morl.runtime.main", node, "--runtime", self.runtimes.get(node, "dds"),
               "--params", self.params]
        for key, value in self.overrides.get(node, {}).items():
            cmd += ["-p", f"{key}:={_yaml(value)}"]
        return cmd

    def start(self, node: str | None = None) -> "Graph":
        for name in ([node] if node else self.nodes):
            proc = subprocess.Popen(self.command(name), env=self.env, stderr=subprocess.PIPE, stdout=self.stderr,
                                    preexec_fn=_die_with_parent(os.getpid()))
            self.procs[name] = proc
            self.tails[name] = _StderrTail(proc.stderr, self.stderr)
            self.tails[name].start()
        return self

    def last_line(self, node: str) -> str:
        """The last line the node wrote on stderr (its error, when it failed), once its output has drained."""
        tail = self.tails.get(node)
        if tail is None:
            return ""
        tail.join(timeout=2.0)
        return tail.last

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
        for name, p in sorted(live.items(), key=lambda item: item[0] in LOSSLESS_NODES):   # lossless ones last
            extra = LOSSLESS_DRAIN_SECONDS if name in LOSSLESS_NODES else 0.0
            try:
                p.wait(timeout=max(deadline + extra - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                p.terminate()
                try:
                    p.wait(timeout=2)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        return {n: p.returncode for n, p in self.procs.items()}

    def supervise(self, stopped=lambda: False, log=print) -> int:
        """Watch every child until the simulator is done (0), a node fails (its exit status, 1 if a signal ended
        it) or ``stopped()`` (a signal: the caller's to answer, 0 here); respawn what may be respawned. ``log``:
        one line per event, for the user. (Polled, not an Event: a signal handler that sets an Event can deadlock
        on its lock.)"""
        while not stopped():
            time.sleep(0.1)
            for name, proc in list(self.procs.items()):
                code = proc.poll()
                if code is None or stopped():          # Ctrl-C reaches the children too: not their failure
                    continue
                if name == "sim_node" and code == 0:
                    return 0
                why = self.last_line(name) or "no output"
                done = self.restarts.get(name, 0)
                if name != "sim_node" and code != CANNOT_START and done < self.respawn.get(name, 0):
                    self.restarts[name] = done + 1
                    log(f"launch: {name} died ({_status(code)}: {why}); respawning it "
                        f"({done + 1} of {self.respawn[name]})")
                    time.sleep(RESPAWN_DELAY)
                    if not stopped():
                        self.start(name)
                    continue
                verb = "could not start" if code == CANNOT_START else "died"
                more = f" after {done} respawns" if done else ""
                log(f"launch: {name} {verb} ({_status(code)}{more}): {why}; stopping the graph")
                return code if code > 0 else 1
        return 0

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


def _status(code: int) -> str:
    return f"killed by {signal.Signals(-code).name}" if code < 0 else f"exit {code}"


def launch(params: str | Path, overrides: dict[str, dict], nodes: tuple[str, ...] | None = None,
           runtime: str = "auto", respawn: dict[str, int] | None = None) -> int:
    """Run a graph until the simulator is done (0), a node fails (non-zero, named), or Ctrl-C / SIGTERM
    (128 + the signal's number)."""
    try:
        graph = Graph(params, overrides, nodes=nodes or NODES, runtime=runtime,
                      respawn={**RESPAWN, **(respawn or {})})
    except DiscoveryError as err:                 # a bad ROS_DOMAIN_ID or range: before any node starts
        print(f"launch: cannot start: {err}", file=sys.stderr)
        return 2
    signalled: list[int] = []

    def on_signal(signum, _frame):
        signalled.append(signum)
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}

    def say(line: str) -> None:
        print(line, file=sys.stderr, flush=True)
    try:
        graph.start()
        say(f"launch: {', '.join(f'{n} ({graph.runtimes[n]})' for n in graph.nodes)} on domain "
            f"{graph.env.get('ROS_DOMAIN_ID') or 0}")
        status = graph.supervise(lambda: bool(signalled), log=say)
    finally:
        codes = graph.stop()
        for s, handler in previous.items():
            signal.signal(s, handler)
    for name in LOSSLESS_NODES:
        if codes.get(name) == -signal.SIGKILL:
            what = (": its bag is readable up to its last complete chunk (uav-morl bag recover rewrites it)"
                    if name == "recorder_node" else "")
            say(f"launch: {name} had to be killed while it closed its output{what}")
            status = status or 1
    if signalled:
        say(f"launch: stopped by {signal.Signals(signalled[0]).name} before the missions were done: "
            + ", ".join(f"{n} {_status(c)}" for n, c in codes.items()))
        return 128 + signalled[0]
    return status
