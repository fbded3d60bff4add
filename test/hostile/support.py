"""The graphs the hostile tests attack: the four nodes on the in-process bus, or as processes over Cyclone DDS with
the probe on the same domain. Assertions read the nodes' counters (in process) or what the probe decodes itself."""

import contextlib
import os
import tempfile
import time
import tracemalloc

from hostile import probe as p

SEED = 1_000_003
REFUSALS = ("undecodable", "malformed", "implausible_slots", "preferences_refused")
"""A node's counters of refused input: each hostile sample moves exactly one of them once."""


@contextlib.contextmanager
def allocations():
    """``with allocations() as peak: ...``: ``peak()`` is the most memory Python held at once inside the block
    (tracemalloc): what a refusal costs, in bytes rather than in seconds of a shared machine."""
    tracemalloc.start()
    held = {}
    try:
        yield lambda: held["peak"]
    finally:
        held["peak"] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()


def local_graph(seed: int = SEED, sim: dict | None = None, policy: dict | None = None, log=None):
    """Simulator, devices, scheduler and the Naive policy on the in-process bus; transitions recorded."""
    from msg_adapters import topics as tp
    from msg_adapters.transition import parse_transition
    from uav_morl.nodes.device_node import Devices
    from uav_morl.nodes.node import status_dict
    from uav_morl.nodes.params import load_node_params
    from uav_morl.nodes.policy_node import PolicyServer
    from uav_morl.nodes.scheduler_node import Scheduler
    from uav_morl.nodes.sim_node import Simulator
    from uav_morl.runtime.local import LocalGraph
    nodes = {"sim_node": Simulator(load_node_params("sim_node", None, {"seed": seed, **(sim or {})})),
             "device_node": Devices(load_node_params("device_node")),
             "scheduler_node": Scheduler(load_node_params("scheduler_node")),
             "policy_node": PolicyServer(load_node_params("policy_node", None, {"policy": "naive", **(policy or {})}))}
    g = LocalGraph(list(nodes.values()), log=log)
    g.by_name = nodes
    g.transitions, g.statuses = [], []
    g.tap(tp.TRANSITION, lambda m: g.transitions.append(parse_transition(m)))
    g.tap(tp.STATUS, lambda m: g.statuses.append(status_dict(m)))
    return g


def inject(g, topic: str, cdr: bytes) -> None:
    """The probe's bytes onto the in-process bus as a publisher's ready-made CDR would go (what the bus decodes on
    delivery, as DDS readers do)."""
    from msg_adapters.encoded import Encoded
    from msg_adapters.topics import TOPICS
    g.inject(topic, Encoded(TOPICS[topic].type, cdr))


def refusals(node) -> int:
    return sum(node.counters.get(k, 0) for k in REFUSALS)


def last_status(g, node: str) -> dict:
    found = [s[f"uav_morl/{node}"] for s in g.statuses if f"uav_morl/{node}" in s]
    return found[-1] if found else {}


def flown(g) -> list[tuple]:
    """What the mission did, slot by slot: position, action applied, collected."""
    return [(tuple(t["position"]), t["action"], t["collected"]) for t in g.transitions]


class DdsGraph:
    """The four node processes on a domain of their own, the probe beside them, the nodes' output in a file."""

    def __init__(self, domain: int, sim: dict | None = None, policy: dict | None = None):
        from uav_morl.runtime.launcher import Graph
        self.domain = domain
        self.log = tempfile.TemporaryFile(mode="w+")
        overrides = {"sim_node": {"seed": SEED, "startup_timeout": 300.0, **(sim or {})},   # however slow the start
                     "policy_node": {"policy": "naive", **(policy or {})}}
        self.graph = Graph(overrides=overrides, domain=domain, stderr=self.log)
        self.probe = p.DdsProbe(domain)
        self.probe.reader("/mission/transition")
        self.probe.reader("/mission/status")
        self.transitions: list[dict] = []
        self.status_payloads: list[bytes] = []

    def poll(self):
        self.transitions += [t for t in map(p.read_transition, self.probe.take("/mission/transition")) if t]
        self.status_payloads += self.probe.take("/mission/status")

    def status(self, node: str) -> dict:
        found = [s for s in self.probe.statuses(self.status_payloads) if s["name"] == f"uav_morl/{node}"]
        return found[-1] if found else {}

    def counters(self, node: str) -> int:
        status = self.status(node)
        return sum(int(status.get(k, 0)) for k in REFUSALS)

    def wait(self, condition, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.poll()
            if condition():
                return True
            time.sleep(0.02)
        return False

    def finish(self, timeout: float = 120.0) -> None:
        sim = self.graph.procs["sim_node"]
        assert self.wait(lambda: sim.poll() is not None, timeout), "the simulator did not finish:\n" + self.output()
        time.sleep(0.3)
        self.poll()
        assert sim.returncode == 0, self.output()

    def alive(self) -> dict[str, bool]:
        return {n: proc.poll() is None for n, proc in self.graph.procs.items()}

    def output(self) -> str:
        self.log.seek(0)
        return self.log.read()

    def __enter__(self):
        os.environ["ROS_DOMAIN_ID"] = str(self.domain)
        self.graph.start()
        return self

    def __exit__(self, *exc):
        self.graph.stop()
