"""An in-process bus: the four nodes in one process, messages through a FIFO, time virtual.

Not a middleware — the logic's test bench and the fast path when no process boundary is wanted. Every message
is serialised to CDR on its way and decoded on delivery, as DDS would, so a node can never share an object with
another node's publisher. Decoding happens inside the per-delivery guard: bytes that do not decode (injected with
:meth:`LocalGraph.inject`) are refused and counted by each subscribing node (:meth:`Node.refused_sample`), as the
DDS runtime does, and so are samples over ``MAX_SAMPLE_BYTES``. When the queue is empty the virtual clock jumps to
the earliest time a node asked to be ticked at, so lockstep timeouts cost no wall-clock time.
"""

import time
from collections import deque
from typing import Any, Callable

from msg_adapters.conversions import MalformedMessage
from msg_adapters.encoded import Encoded
from uav_morl.nodes.node import Node
from msg_adapters.topics import MAX_SAMPLE_BYTES, TOPICS


class LocalGraph:
    def __init__(self, nodes: list[Node], log: Callable[[str, str, str], None] | None = None):
        self.nodes = nodes
        self.queue: deque = deque()
        self.now = 0.0
        self.handlers: dict[str, list[tuple[Node, Callable]]] = {}
        self.taps: dict[str, list[Callable]] = {}
        self.latched: dict[str, list[tuple[bytes, int]]] = {}
        self.refused: dict[str, int] = {}
        self.undecodable: dict[str, int] = {}
        self._log = log or (lambda node, level, text: None)
        self.wake = {id(n): 0.0 for n in nodes}

    def tap(self, topic: str, callback: Callable[[Any], None]) -> None:
        """See every message on ``topic`` that decodes (a test's or a recorder's subscription)."""
        self.taps.setdefault(topic, []).append(callback)

    def inject(self, topic: str, msg: Any) -> None:
        """Publish from outside the graph (``uav-morl preference``'s role): a message, or CDR bytes (with their
        encapsulation header) as a probe would write them."""
        self._publish(topic, msg)

    def start(self) -> None:
        for node in self.nodes:
            self._subscribe(node)

    def join(self, node: Node) -> None:
        """A node that joins the running graph late (a restarted one): it gets the latched topics' history."""
        self.nodes.append(node)
        self.wake[id(node)] = self.now
        self._subscribe(node)

    def _subscribe(self, node: Node) -> None:
        node.start(_Port(self, node))
        for topic, handler in node.subscriptions().items():
            self.handlers.setdefault(topic, []).append((node, handler))
            for cdr, sent in self.latched.get(topic, []):       # transient local: late joiners get the history
                self.queue.append((topic, cdr, sent, [(node, handler)]))

    def _publish(self, topic: str, msg: Any) -> None:
        spec = TOPICS[topic]
        if isinstance(msg, (bytes, bytearray)):
            cdr = bytes(msg)
        else:
            cdr = msg.cdr if isinstance(msg, Encoded) else msg.serialize()
        sent = time.time_ns()
        if spec.latched:
            self.latched.setdefault(topic, []).append((cdr, sent))
        self.queue.append((topic, cdr, sent, list(self.handlers.get(topic, []))))

    def run(self, until: Callable[[], bool] | None = None, max_time: float = 1e9) -> None:
        """Deliver and tick until every node is finished (or ``until()``), the clock capped at ``max_time``."""
        until = until or (lambda: any(n.finished for n in self.nodes) and not self.queue)
        while not until() and self.now <= max_time:
            if self.queue:
                self._deliver(*self.queue.popleft())
                continue
            for node in self.nodes:
                node.refusals_due(self.now)
                if self.wake[id(node)] <= self.now:
                    self.wake[id(node)] = self.now + max(node.tick(self.now), 1e-6)
            if not self.queue:
                self.now = max(self.now, min(self.wake.values()))

    def _deliver(self, topic: str, cdr: bytes, sent: int, handlers: list[tuple[Node, Callable]]) -> None:
        if len(cdr) > MAX_SAMPLE_BYTES:                # refused undecoded, as the DDS runtime does
            for node, handler in handlers:
                if node.raw:
                    handler(cdr)
                else:
                    node.refuse(topic, "oversized", f"a sample of {len(cdr):,} bytes, more than "
                                                    f"{MAX_SAMPLE_BYTES:,}", what="a sample")
            return
        try:
            msg = TOPICS[topic].type.deserialize(cdr)
        except Exception as err:                       # not this type's CDR: every subscriber refuses it
            self.undecodable[topic] = self.undecodable.get(topic, 0) + 1
            for node, handler in handlers:
                if node.raw:
                    handler(cdr)
                else:
                    node.refused_sample(topic, err)
            return
        for tap in self.taps.get(topic, []):
            tap(msg)
        for node, handler in handlers:
            node.arrived_ns = sent
            try:
                handler(cdr if node.raw else msg)
            except MalformedMessage:
                self.refused[topic] = self.refused.get(topic, 0) + 1


class _Port:
    def __init__(self, graph: LocalGraph, node: Node):
        self.graph, self.node = graph, node

    def publish(self, topic: str, msg: Any) -> None:
        self.graph._publish(topic, msg)

    def log(self, level: str, text: str) -> None:
        self.graph._log(self.node.name, level, text)
