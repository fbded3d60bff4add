"""Writing rosbag2-compatible MCAP (DESIGN.md §7): profile ``ros2``, ``ros2msg`` schemas, ``cdr`` messages,
zstd-compressed chunks, a Statistics record and each channel's ``offered_qos_profiles``.

Nothing is lost on a stop: :meth:`BagWriter.close` (what SIGINT/SIGTERM lead to) writes the summary and footer.
On SIGKILL the file holds every chunk completed so far — the file is unbuffered at the OS level, so a chunk is on
disk as soon as it is written — and :func:`uav_morl.bags.reader.read_bag` reads it up to its last whole chunk.
``chunk_size`` bounds what a kill can lose (default 64 KiB: about 40 slots of the graph).
"""

from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from msg_adapters.schema import ros2msg, ros_name
from msg_adapters.topics import TOPICS

LIBRARY = "uav_morl"

_QOS = """- history: 3
  depth: 0
  reliability: 1
  durability: {durability}
  deadline:
    sec: 2147483647
    nsec: 4294967295
  lifespan:
    sec: 2147483647
    nsec: 4294967295
  liveliness: 1
  liveliness_lease_duration:
    sec: 2147483647
    nsec: 4294967295
  avoid_ros_namespace_conventions: false"""


def offered_qos_profiles(latched: bool) -> str:
    """rosbag2's YAML for the writer's QoS: reliable, volatile (2) or transient local (1)."""
    return _QOS.format(durability=1 if latched else 2)


class UnbufferedFile:
    """What the mcap writer writes to: every write goes straight to the OS (the mcap writer would wrap a raw file
    in a Python buffer of its own, which a killed process never flushes)."""

    def __init__(self, raw):
        self.raw, self.position = raw, 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            n = self.raw.write(view)
            view = view[n:]
            self.position += n
        return len(data)

    def tell(self) -> int:
        return self.position

    def flush(self) -> None:
        pass


class BagWriter:
    """``write(topic, msg, log_time_ns)`` for the graph's topics (or ``write_raw`` with CDR bytes already made)."""

    def __init__(self, path: str | Path, chunk_size: int = 64 * 1024, compression: str = "zstd"):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb", buffering=0)
        kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in kinds:
            raise ValueError(f"compression must be one of {', '.join(kinds)}, got {compression!r}")
        self._writer = Writer(UnbufferedFile(self._file), chunk_size=chunk_size, compression=kinds[compression])
        self._writer.start(profile="ros2", library=LIBRARY)
        self._schemas: dict[type, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self.messages = 0
        self.closed = False

    def channel(self, topic: str, msg_type: type | None = None, latched: bool | None = None) -> int:
        if topic not in self._channels:
            spec = TOPICS.get(topic)
            msg_type = msg_type or spec.type
            latched = spec.latched if latched is None and spec else bool(latched)
            if msg_type not in self._schemas:
                self._schemas[msg_type] = self._writer.register_schema(ros_name(msg_type), "ros2msg",
                                                                       ros2msg(msg_type).encode())
            self._channels[topic] = self._writer.register_channel(
                topic, "cdr", self._schemas[msg_type], {"offered_qos_profiles": offered_qos_profiles(latched)})
            self._sequence[topic] = 0
        return self._channels[topic]

    def write(self, topic: str, msg: Any, log_time_ns: int) -> None:
        self.write_raw(topic, msg.serialize(), log_time_ns, type(msg))

    def write_raw(self, topic: str, cdr: bytes, log_time_ns: int, msg_type: type | None = None) -> None:
        channel = self.channel(topic, msg_type)
        self._sequence[topic] += 1
        self._writer.add_message(channel, log_time=int(log_time_ns), data=cdr, publish_time=int(log_time_ns),
                                 sequence=self._sequence[topic])
        self.messages += 1

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._writer.finish()
            self._file.close()

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
