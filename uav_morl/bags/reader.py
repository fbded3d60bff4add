"""Reading the project's MCAP bags (or any rosbag2 MCAP of the graph's topics), whole or up to where they broke.

:func:`read_bag` walks the file record by record (never trusting a summary that a killed recorder did not
write), decodes each message with the :mod:`msg_adapters` shape its schema names, and stops at the first
truncated or corrupt record with a :class:`BagDamage` that says which file, at which byte and after how many
messages; what was read before stays usable (``on_damage="keep"``).
"""

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from msg_adapters.schema import ros_name
from msg_adapters.topics import TOPICS

SHAPES = {ros_name(spec.type): spec.type for spec in TOPICS.values()}


class BagDamage(ValueError):
    """A bag that ends early or holds a corrupt record."""

    def __init__(self, path: Path, offset: int, messages: int, cause: str):
        super().__init__(f"{path}: damaged at byte {offset:,} after {messages:,} messages ({cause})")
        self.path, self.offset, self.messages, self.cause = path, offset, messages, cause


@dataclass
class BagMessage:
    topic: str
    log_time_ns: int
    msg: Any


class _Counting(io.RawIOBase):
    def __init__(self, raw):
        self.raw, self.offset = raw, 0

    def readable(self):
        return True

    def readinto(self, buffer):
        n = self.raw.readinto(buffer)
        self.offset += n or 0
        return n


def read_bag(path: str | Path, topics: set[str] | None = None, damage: list | None = None) -> Iterator[BagMessage]:
    """The bag's messages in file order (the writer's log-time order).

    A damaged bag raises :class:`BagDamage` at the point of damage; with a ``damage`` list, the error is appended
    to it instead and the iteration simply ends there.
    """
    path = Path(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    count = 0
    with open(path, "rb") as fh:
        stream = _Counting(fh)
        records = StreamReader(stream, validate_crcs=True).records
        try:
            for record in records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    if topics is not None and channel.topic not in topics:
                        continue
                    shape = SHAPES.get(schemas[channel.schema_id].name)
                    if shape is None:
                        continue
                    count += 1
                    yield BagMessage(channel.topic, record.log_time, shape.deserialize(record.data))
        except Exception as err:                     # anything a damaged record can raise (mcap, struct, zstd, CDR)
            cause = f"{type(err).__name__}: {err}" if str(err) else type(err).__name__
            error = BagDamage(path, stream.offset, count, cause)
            if damage is None:
                raise error from None
            damage.append(error)
