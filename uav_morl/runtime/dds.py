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

Samples are taken as the bytes that came off the wire and decoded one at a time inside the per-sample guard:
cyclonedds' ``DataReader.take`` decodes a whole take at once, outside any handler, so one sample that does not
decode (a string that is not UTF-8, truncated CDR, another type's bytes) would raise out of the loop and end the
node with the take's other samples. Here such a sample is refused and counted (:meth:`Node.refused_sample`) and
the others are handled; one over ``MAX_SAMPLE_BYTES`` is refused without decoding (``oversized``).
"""

import os
import sys
import time
import traceback

from cyclonedds.core import DDSException, GuardCondition, InstanceState, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from msg_adapters.encoded import Encoded
from uav_morl.nodes.node import Node
from msg_adapters.topics import TOPICS, reader_depth, writer_depth
from uav_morl import UserError
from uav_morl.runtime.discovery import configure_cyclone, domain_id
from uav_morl.runtime.ending import ACK_SECONDS, drain_bound
from uav_morl.runtime.log_format import console_line
from msg_adapters.quoting import quote

#: Times a count of matched endpoints is asked again when one matched during the asking (``matched_count``).
MATCH_RETRIES = 8


def matched_count(ask) -> int:
    """The length of ``ask()``, a list of matched endpoints. cyclonedds-python sizes its list by one call and fills
    it by a second, and an endpoint matched in between makes it index past the list's end: then it is asked again."""
    for _ in range(MATCH_RETRIES):
        try:
            return len(ask())
        except IndexError:
            continue
    return len(ask())


def matched_readers(writer: DataWriter) -> int:
    """The readers matched to ``writer``."""
    return matched_count(writer.get_matched_subscriptions)


def matched_writers(reader: DataReader) -> int:
    """The writers matched to ``reader``."""
    return matched_count(reader.get_matched_publications)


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


class DdsConfigurationError(UserError, ValueError):
    """``ROS_DOMAIN_ID`` or ``CYCLONEDDS_URI`` that no participant can be made with."""


def check_cyclonedds_uri() -> None:
    """Every file ``CYCLONEDDS_URI`` names exists (Cyclone itself only says "Non specific error")."""
    uri = os.environ.get("CYCLONEDDS_URI", "")
    for item in (part.strip() for part in uri.split(",")):
        if not item or item.startswith("<"):                 # inline XML
            continue
        path = item[len("file://"):] if item.startswith("file://") else item
        if not os.path.isfile(os.path.expanduser(path)):
            raise DdsConfigurationError(f"CYCLONEDDS_URI names {quote(path)}, which is not a file; set it to "
                                        f"file:///path/to/cyclonedds.xml, to inline <CycloneDDS> XML, or unset it")


def dds_topic_name(topic: str) -> str:
    return "rt" + topic


class DdsParticipant:
    """A participant with the graph's topics, writers and readers created on demand (also used by the CLI)."""

    def __init__(self):
        configure_environment()
        domain = domain_id()
        check_cyclonedds_uri()
        try:
            self.dp = DomainParticipant(domain)
        except DDSException:
            raise DdsConfigurationError(f"Cyclone DDS could not join domain {domain} with CYCLONEDDS_URI = "
                                        f"{quote(os.environ.get('CYCLONEDDS_URI', ''))} (its own message is "
                                        f"above)") from None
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

    def take(self, reader: DataReader, topic: str, n: int = 256) -> tuple[list, list[Exception]]:
        """Up to ``n`` samples of ``topic``, decoded one by one (``DataReader.take`` would raise on the first that
        does not decode, losing the others), and the errors of those that did not."""
        from cyclonedds._clayer import ddspy_take
        got = ddspy_take(reader._ref, SampleState.Any | ViewState.Any | InstanceState.Any, n)
        if isinstance(got, int):
            raise DDSException(got, f"taking {topic}")
        decoded, errors = [], []
        for data, info in got:
            if info.valid_data:
                try:
                    decoded.append(TOPICS[topic].type.deserialize(data))
                except Exception as err:
                    errors.append(err)
        return decoded, errors

    def publish(self, topic: str, msg) -> None:
        if TOPICS[topic].acked_before_replaced and topic in self.writers:
            try:
                self.writers[topic].wait_for_acks(duration(seconds=ACK_SECONDS))
            except Exception:              # no matched reader: nothing to wait for
                pass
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
        return matched_readers(self.writer(topic))

    def flush(self, seconds: float = ACK_SECONDS) -> None:
        """Wait until every reliable reader acknowledged what was written (before leaving), at most ``seconds``
        for all the writers together."""
        end = time.monotonic() + seconds
        for w in self.writers.values():
            try:
                w.wait_for_acks(duration(seconds=max(end - time.monotonic(), 0.0)))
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

    def writers_matched(self, topic: str) -> int:
        """Writers matched to this node's reader of ``topic`` (asked while a node waits for its peers, not per slot)."""
        return matched_writers(next(reader for t, reader, _ in self.readers if t == topic))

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
            self.node.refusals_due(now)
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
        self.guard.set(False)                           # set by stop(): the waits below are to wait
        longest, quiet = drain_bound(self.node.lossless)   # what has arrived is still handled (runtime.ending)
        now = time.monotonic()
        deadline, last = now + longest, now
        while time.monotonic() < deadline:
            if self._drain():
                last = time.monotonic()
            elif time.monotonic() - last >= quiet:
                break
            else:
                self.waitset.wait(duration(seconds=min(quiet, 0.05)))
        self.flush()

    def _drain(self) -> int:
        """Take what every reader holds as bytes and hand it over sample by sample: decoded inside the guard
        (a raw node, a recorder, gets the bytes with the writer's timestamp in ns since the epoch)."""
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
                if not info.valid_data:                           # a writer left (InvalidSample)
                    continue
                handled += 1
                try:
                    if self.node.raw:
                        handler(bytes(data), info.source_timestamp)
                        continue
                    self.node.receive(topic, handler, data, info.source_timestamp)   # refusals are counted there
                except Exception:
                    self.errors += 1
                    self.log("error", f"handler of {topic} failed:\n{traceback.format_exc()[-4000:]}")
        return handled
