"""An in-process bus: the four nodes in one process, messages through a FIFO, time virtual.

Not a middleware — the logic's test bench and the fast path when no process boundary is wanted. Every message
is serialised to CDR and back on its way, as DDS would, so a node can never share an object with another.
When the queue is empty the virtual clock jumps to the earliest time a node asked to be ticked at, so lockstep
timeouts cost no wall-clock time.
"""

from collections import deque
from typing import Any, Callable

from msg_adapters.conversions import MalformedMessage
from msg_adapters.encoded import Encoded
from uav_morl.nodes.node import Node
from msg_adapters.topics import TOPICS


class LocalGraph:
    def __init__(self, nodes: list[Node], log: Callable[[str, str, str], None] | None = None):
        self.nodes = nodes
        self.queue: deque = deque()
        self.now = 0.0
        self.handlers: dict[str, list[Callable]] = {}
        self.taps: dict[str, list[Callable]] = {}
        self.latched: dict[str, list[Any]] = {}
        self.refused: dict[str, int] = {}
        self._log = log or (lambda node, level, text: None)
        self.wake = {id(n): 0.0 for n in nodes}

    def tap(self, topic: str, callback: Callable[[Any], None]) -> None:
        """See every message on ``topic`` (a test's or a recorder's subscription)."""
        self.taps.setdefault(topic, []).append(callback)

    def inject(self, topic: str, msg: Any) -> None:
        """Publish from outside the graph (``uav-morl preference``'s role)."""
        self._publish(topic, msg)

    def start(self) -> None:
        for node in self.nodes:
            node.start(_Port(self, node))
            for topic, handler in node.subscriptions().items():
                if node.raw:
                    handler = (lambda h: lambda msg: h(msg.serialize()))(handler)
                self.handlers.setdefault(topic, []).append(handler)
                for msg in self.latched.get(topic, []):       # transient local: late joiners get the history
                    self.queue.append((topic, msg, [handler]))

    def _publish(self, topic: str, msg: Any) -> None:
        spec = TOPICS[topic]
        wire = msg.decode() if isinstance(msg, Encoded) else type(msg).deserialize(msg.serialize())
        if spec.latched:
            self.latched.setdefault(topic, []).append(wire)
        self.queue.append((topic, wire, list(self.handlers.get(topic, []))))

    def run(self, until: Callable[[], bool] | None = None, max_time: float = 1e9) -> None:
        """Deliver and tick until every node is finished (or ``until()``), the clock capped at ``max_time``."""
        until = until or (lambda: any(n.finished for n in self.nodes) and not self.queue)
        while not until() and self.now <= max_time:
            if self.queue:
                topic, msg, handlers = self.queue.popleft()
                for tap in self.taps.get(topic, []):
                    tap(msg)
                for handler in handlers:
                    try:
                        handler(msg)
                    except MalformedMessage:
                        self.refused[topic] = self.refused.get(topic, 0) + 1
                continue
            for node in self.nodes:
                if self.wake[id(node)] <= self.now:
                    self.wake[id(node)] = self.now + max(node.tick(self.now), 1e-6)
            if not self.queue:
                self.now = max(self.now, min(self.wake.values()))


class _Port:
    def __init__(self, graph: LocalGraph, node: Node):
        self.graph, self.node = graph, node

    def publish(self, topic: str, msg: Any) -> None:
        self.graph._publish(topic, msg)

    def log(self, level: str, text: str) -> None:
        self.graph._log(self.node.name, level, text)
