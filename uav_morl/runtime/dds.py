"""The Cyclone DDS runtime: a node of the graph in its own process, with ROS 2's wire conventions (DESIGN.md §6).

What makes ROS 2 tools on the same domain see these topics, and what this module therefore does:

* the DDS topic of ``/uav/pose`` is ``rt/uav/pose``; its type name is ``geometry_msgs::msg::dds_::PoseStamped_``
  (the ``@final`` IdlStructs of :mod:`msg_adapters`, XCDR1, keyless);
* QoS is rclpy's default — reliable (infinite blocking), volatile, keep last 10, writers that do not autodispose
  — and transient local, keep last 1, for latched topics;
* the domain is ``ROS_DOMAIN_ID`` (default 0), and discovery follows ``ROS_AUTOMATIC_DISCOVERY_RANGE`` and
  ``ROS_STATIC_PEERS`` as in every ROS 2 process (:mod:`.discovery`; unset, loopback only: nothing is offered
  beyond this machine), unless ``CYCLONEDDS_URI`` says otherwise.

The loop is single-threaded: a WaitSet wakes on data (or at the node's next tick), samples are taken and handed to
the node's handlers one at a time, then the node is ticked.
"""

import os
import sys
import time
import traceback

from cyclonedds.core import GuardCondition, InstanceState, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from msg_adapters.conversions import MalformedMessage
from msg_adapters.encoded import Encoded
from uav_morl.nodes.node import Node
from msg_adapters.topics import TOPICS, reader_depth, writer_depth
from uav_morl.runtime.discovery import configure_cyclone, domain_id


def _qos(topic: str, depth: int | None, writer: bool) -> Qos:
    """Reliable with infinite blocking; transient local where latched; keep last ``depth`` (None: keep all)."""
    policies = [Policy.Reliability.Reliable(duration(infinite=True)),
                Policy.Durability.TransientLocal if TOPICS[topic].latched else Policy.Durability.Volatile,
                Policy.History.KeepAll if depth is None else Policy.History.KeepLast(depth)]
    if writer:
        policies.append(Policy.WriterDataLifecycle(autodispose=False))
    return Qos(*policies)


def configure_environment() -> None:
    """Cyclone configured by ROS 2's discovery conventions unless the user configured it (:mod:`.discovery`);
    inherited by every child process."""
    configure_cyclone()


def console_line(level: str, name: str, text: str) -> str:
    """A log line as rclpy prints it: ``RCUTILS_CONSOLE_OUTPUT_FORMAT``, by default
    ``[{severity}] [{time}] [{name}]: {message}``, so both runtimes' logs read (and grep) alike."""
    fields = {"severity": level.upper(), "time": f"{time.time():.9f}", "name": name, "message": text}
    return _CONSOLE_FORMAT.format_map(_Blank(fields))


class _Blank(dict):
    def __missing__(self, key):            # {function_name}, {line_number}, ...: nothing to say here
        return ""


_CONSOLE_FORMAT = os.environ.get("RCUTILS_CONSOLE_OUTPUT_FORMAT") or "[{severity}] [{time}] [{name}]: {message}"


def dds_topic_name(topic: str) -> str:
    return "rt" + topic


class DdsParticipant:
    """A participant with the graph's topics, writers and readers created on demand (also used by the CLI)."""

    def __init__(self):
        configure_environment()
        self.dp = DomainParticipant(domain_id())
        self.topics: dict[str, Topic] = {}
        self.writers: dict[str, DataWriter] = {}

    def topic(self, name: str) -> Topic:
        if name not in self.topics:
            self.topics[name] = Topic(self.dp, dds_topic_name(name), TOPICS[name].type)
        return self.topics[name]

    def writer(self, name: str) -> DataWriter:
        if name not in self.writers:
            self.writers[name] = DataWriter(self.dp, self.topic(name), qos=_qos(name, writer_depth(name), True))
        return self.writers[name]

    def reader(self, name: str, lossless: bool = False) -> DataReader:
        return DataReader(self.dp, self.topic(name), qos=_qos(name, reader_depth(name, lossless), False))

    def publish(self, topic: str, msg) -> None:
        if isinstance(msg, Encoded):                      # bytes made already: written as they are
            from cyclonedds._clayer import ddspy_write
            cdr = msg.cdr.ljust((len(msg.cdr) + 3) & ~3, b"\0")
            writer = self.writer(topic)
            if ddspy_write(writer._ref, cdr) < 0:
                raise RuntimeError(f"writing {len(cdr)} encoded bytes on {topic} failed")
            return
        self.writer(topic).write(msg)

    def matched(self, topic: str) -> int:
        """Readers matched to this participant's writer of ``topic``."""
        return len(self.writer(topic).get_matched_subscriptions())

    def flush(self, seconds: float = 1.0) -> None:
        """Wait until every reliable reader acknowledged what was written (before leaving)."""
        for w in self.writers.values():
            try:
                w.wait_for_acks(duration(seconds=seconds))
            except Exception:              # a writer without matched readers has nothing to wait for
                pass


class DdsRuntime(DdsParticipant):
    """Runs one :class:`~uav_morl.nodes.node.Node` until it finishes or :meth:`stop` is called."""

    def __init__(self, node: Node):
        super().__init__()
        self.node = node
        self.stopping = False
        self.full_take = False
        self.errors = 0
        for topic in node.publishes:
            self.writer(topic)
        self.waitset = WaitSet(self.dp)
        self.readers = []
        for topic, handler in node.subscriptions().items():
            reader = self.reader(topic, lossless=node.lossless)
            self.waitset.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))
            self.readers.append((topic, reader, handler))
        self.guard = GuardCondition(self.dp)
        self.waitset.attach(self.guard)
        # cyclonedds builds a type's (de)serialiser on first use, which takes tens of milliseconds: do it now,
        # not in the middle of the first slot
        for topic in set(node.publishes) | set(node.subscriptions()):
            cls = TOPICS[topic].type
            cls.deserialize(cls().serialize())

    def log(self, level: str, text: str) -> None:
        print(console_line(level, self.node.name, text), file=sys.stderr, flush=True)

    def stop(self) -> None:
        """Safe from a signal handler: the loop ends at its next wake-up."""
        self.stopping = True
        self.guard.set(True)

    def spin(self) -> None:
        try:
            self._spin()
        finally:
            self.node.close()

    def _spin(self) -> None:
        self.node.start(self)
        next_tick = 0.0
        while not self.node.finished and not self.stopping:
            handled = self._drain()
            now = time.monotonic()
            if handled or now >= next_tick:
                next_tick = now + max(self.node.tick(now), 0.0)
            if self.node.finished:
                break
            if handled and not self.full_take and self.node.batch_seconds > 0:   # after a full take, go on at once
                time.sleep(self.node.batch_seconds)           # let a batch gather (keep-all: nothing is lost)
                continue
            wait = next_tick - time.monotonic()
            if wait > 0:
                self.waitset.wait(duration(seconds=min(wait, 0.5)))
        deadline = time.monotonic() + 1.0              # what has arrived is still handled (a recorder's last slots)
        while self._drain() and time.monotonic() < deadline:
            pass
        self.flush()

    def _drain(self) -> int:
        if self.node.raw:
            return self._drain_raw()
        handled = 0
        for topic, reader, handler in self.readers:
            for sample in reader.take(N=256):
                if not isinstance(sample, TOPICS[topic].type):     # InvalidSample: a writer left
                    continue
                handled += 1
                try:
                    handler(sample)
                except MalformedMessage:
                    pass                                          # refused: the node counted and logged it
                except Exception:
                    self.errors += 1
                    self.log("error", f"handler of {topic} failed:\n{traceback.format_exc()}")
        return handled

    def _drain_raw(self) -> int:
        """The CDR bytes as they came off the wire, with the writer's timestamp (ns since the epoch): no
        deserialising, for a recorder."""
        from cyclonedds._clayer import ddspy_take
        mask = SampleState.Any | ViewState.Any | InstanceState.Any
        handled = 0
        self.full_take = False                        # some reader had more than one take holds: more is waiting
        for topic, reader, handler in self.readers:
            got = ddspy_take(reader._ref, mask, 256)
            if isinstance(got, int):
                self.log("error", f"taking {topic} failed (DDS code {got})")
                continue
            self.full_take = self.full_take or len(got) == 256
            for data, info in got:
                if info.valid_data:
                    handled += 1
                    handler(bytes(data), info.source_timestamp)
        return handled
