"""Reading the project's MCAP bags (or any rosbag2 MCAP of the graph's topics), whole or up to where they broke.

:func:`walk` goes through the file record by record (never trusting a summary that a killed recorder did not
write) and stops at the first truncated or corrupt record with a :class:`BagDamage` that names the file, the byte
where that record starts — where the file really broke, not how far it was read ahead — and how many messages came
before. Nothing is read or inflated beyond what the file holds: a record's length is checked against the file's
size before it is read, and a chunk's declared uncompressed size against ``max_chunk_bytes`` before it is inflated
(an 8 KB chunk may declare 256 MiB of zeros) and against what inflating it gives.

:func:`read_bag` decodes each message with the :mod:`msg_adapters` shape its schema names. A message that does not
decode (or names a channel no record declared) is damage of that message only: it is skipped and reported in
``undecodable``, and the rest of the bag is read. What was read before a damage stays usable (``damage=[...]``).
"""

import io
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, DataEnd, Footer, Header, Message, Metadata, Schema

from msg_adapters.quoting import quote
from msg_adapters.schema import ros_name
from msg_adapters.topics import TOPICS
from uav_morl import UserError

SHAPES = {ros_name(spec.type): spec.type for spec in TOPICS.values()}
MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_BYTES = 64 * 2 ** 20
"""A chunk that declares more uncompressed bytes is damage, not inflated (the project's writers make chunks of
64 KiB – 1 MiB, plus at most one message)."""
_RECORDS = {Opcode.HEADER: Header.read, Opcode.SCHEMA: Schema.read, Opcode.CHANNEL: Channel.read,
            Opcode.DATA_END: DataEnd.read, Opcode.FOOTER: Footer.read, Opcode.METADATA: Metadata.read,
            Opcode.ATTACHMENT: Attachment.read}
"""The records :func:`walk` hands out (messages and chunks apart); the index and summary records are skipped."""


class BagDamage(UserError, ValueError):
    """A bag that ends early or holds a corrupt record."""

    def __init__(self, path: Path, offset: int, messages: int, cause: str):
        super().__init__(f"{path}: damaged at byte {offset:,} after {messages:,} messages ({cause})")
        self.path, self.offset, self.messages, self.cause = path, offset, messages, cause


@dataclass
class BagMessage:
    topic: str
    log_time_ns: int
    msg: Any


@dataclass
class Undecodable:
    """A message that was skipped: its topic (or channel), when it was logged, and why."""
    path: Path
    topic: str
    log_time_ns: int
    cause: str

    def __str__(self) -> str:
        return f"{self.path.name}: a {self.topic} message logged at {self.log_time_ns} ns was skipped ({self.cause})"


class _Broken(Exception):
    def __init__(self, offset: int, cause: str):
        super().__init__(cause)
        self.offset, self.cause = offset, cause


def walk(path: str | Path, max_chunk_bytes: int = MAX_CHUNK_BYTES, damage: list | None = None) -> Iterator[Any]:
    """Every Header, Schema, Channel, Message, Metadata, Attachment, DataEnd and Footer record of the bag in file
    order, a chunk's records in their place. Raises :class:`BagDamage` where the file broke (or, with a
    ``damage`` list, appends it there and ends)."""
    path = Path(path)
    messages = 0
    try:
        with open(path, "rb") as fh:
            for record in _records(fh, os.fstat(fh.fileno()).st_size, max_chunk_bytes):
                messages += isinstance(record, Message)
                yield record
    except _Broken as err:
        error = BagDamage(path, err.offset, messages, err.cause)
        if damage is None:
            raise error from None
        damage.append(error)


def _records(fh, size: int, max_chunk_bytes: int) -> Iterator[Any]:
    if fh.read(8) != MAGIC:
        raise _Broken(0, "not an MCAP file: its first 8 bytes are not the MCAP magic" if size else "an empty file")
    offset, crc, data_end = 8, zlib.crc32(MAGIC), False
    while True:
        prefix = fh.read(9)
        if not prefix:
            raise _Broken(offset, "the file ends here, without a footer (a recorder that was killed?)")
        if len(prefix) < 9:
            raise _Broken(offset, f"a record header cut short ({len(prefix)} of 9 bytes)")
        opcode, length = struct.unpack("<BQ", prefix)
        if opcode == 0:
            raise _Broken(offset, "a record of opcode 0x00, which MCAP does not have")
        if length > size - offset - 9:
            raise _Broken(offset, f"a record of {length:,} bytes runs {length - (size - offset - 9):,} bytes past "
                                  f"the end of the file")
        body = fh.read(length)
        if opcode == Opcode.DATA_END:
            data_end = True
            record = _parse(opcode, body, offset)
            if record.data_section_crc not in (0, crc):
                raise _Broken(offset, f"the data section's CRC is {crc:#010x}, the file says "
                                      f"{record.data_section_crc:#010x}")
            yield record
        elif not data_end:
            crc = zlib.crc32(body, zlib.crc32(prefix, crc))
            if opcode == Opcode.CHUNK:
                yield from _chunk(body, offset, max_chunk_bytes)
            elif opcode == Opcode.MESSAGE:
                yield _message(body, offset)
            elif opcode in _RECORDS:
                yield _parse(opcode, body, offset)
        elif opcode == Opcode.FOOTER:                 # the summary section (after DataEnd) repeats what came before
            yield _parse(opcode, body, offset)
            if fh.read(8) != MAGIC:
                raise _Broken(offset + 9 + length, "the file does not end with the MCAP magic after its footer")
            return
        offset += 9 + length


def _parse(opcode: int, body: bytes, offset: int):
    try:
        return _RECORDS[opcode](ReadDataStream(io.BytesIO(body)))
    except Exception as err:                          # a record whose fields run past its length, bad UTF-8, ...
        raise _Broken(offset, f"a corrupt {Opcode(opcode).name.lower()} record ({type(err).__name__}: "
                              f"{quote(str(err))})") from None


def _message(body: bytes, offset: int) -> Message:
    if len(body) < 22:
        raise _Broken(offset, f"a message record of {len(body)} bytes, shorter than its fixed fields")
    channel_id, sequence, log_time, publish_time = struct.unpack_from("<HIQQ", body)
    return Message(channel_id=channel_id, sequence=sequence, log_time=log_time, publish_time=publish_time,
                   data=body[22:])


def _chunk(body: bytes, offset: int, max_chunk_bytes: int) -> Iterator[Any]:
    """The records of a chunk, inflated only after its declared size was checked."""
    try:
        _, _, declared, expected_crc, name_length = struct.unpack_from("<QQQII", body)
        compression = body[32:32 + name_length].decode()
        (stored,) = struct.unpack_from("<Q", body, 32 + name_length)
    except (struct.error, UnicodeDecodeError) as err:
        raise _Broken(offset, f"a corrupt chunk header ({type(err).__name__})") from None
    data = body[40 + name_length:40 + name_length + stored]
    if len(data) != stored:
        raise _Broken(offset, f"a chunk whose records ({stored:,} bytes) run past its length")
    if declared > max_chunk_bytes:
        raise _Broken(offset, f"a chunk declares {declared:,} uncompressed bytes, more than the limit of "
                              f"{max_chunk_bytes:,}")
    try:
        if compression == "zstd":
            records = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data)).read(declared + 1)
        elif compression == "lz4":
            records = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=declared + 1)
        elif compression == "":
            records = data
        else:
            raise _Broken(offset, f"a chunk compressed with {quote(compression)}, not zstd or lz4")
    except (zstandard.ZstdError, RuntimeError, ValueError) as err:
        raise _Broken(offset, f"a chunk that does not inflate ({type(err).__name__}: {quote(str(err))})") from None
    if len(records) != declared:
        raise _Broken(offset, f"a chunk declares {declared:,} uncompressed bytes and inflates to "
                              f"{'more' if len(records) > declared else f'{len(records):,}'}")
    if expected_crc and zlib.crc32(records) != expected_crc:
        raise _Broken(offset, "a chunk whose records fail their CRC")
    at = 0
    while at < len(records):
        if len(records) - at < 9:
            raise _Broken(offset, "a chunk whose last record header is cut short")
        opcode, length = struct.unpack_from("<BQ", records, at)
        if length > len(records) - at - 9:
            raise _Broken(offset, f"a chunk's record of {length:,} bytes runs past the chunk's end")
        inner = records[at + 9:at + 9 + length]
        if opcode == Opcode.MESSAGE:
            yield _message(inner, offset)
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            yield _parse(opcode, inner, offset)
        else:                                         # a chunk holds schemas, channels and messages only
            raise _Broken(offset, f"a chunk holding a record of opcode {opcode:#04x}")
        at += 9 + length


def read_bag(path: str | Path, topics: set[str] | None = None, damage: list | None = None,
             undecodable: list | None = None, max_chunk_bytes: int = MAX_CHUNK_BYTES) -> Iterator[BagMessage]:
    """The bag's messages in file order: a :class:`BagWriter`'s order of writing, which for the recorder node is
    take order, topic by topic within a batch, not log-time order (sort by ``log_time_ns`` where it matters).

    A damaged bag raises :class:`BagDamage` at the point of damage; with a ``damage`` list, the error is appended
    to it instead and the iteration simply ends there. A message that does not decode is skipped, and appended as
    an :class:`Undecodable` to ``undecodable`` when one is given.
    """
    path = Path(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in walk(path, max_chunk_bytes, damage):
        if isinstance(record, Schema):
            schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            channels.setdefault(record.id, record)
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                _skip(undecodable, path, f"channel {record.channel_id}", record.log_time,
                      "no channel record declares it")
                continue
            if topics is not None and channel.topic not in topics:
                continue
            schema = schemas.get(channel.schema_id)
            shape = SHAPES.get(schema.name) if schema is not None else None
            if shape is None:
                continue                                  # a type the graph does not use
            try:
                msg = shape.deserialize(record.data)
            except Exception as err:                      # not this type's CDR: this message only
                _skip(undecodable, path, channel.topic, record.log_time,
                      f"{type(err).__name__}: {quote(str(err))}")
                continue
            yield BagMessage(channel.topic, record.log_time, msg)


def _skip(undecodable: list | None, path: Path, topic: str, log_time: int, cause: str) -> None:
    if undecodable is not None:
        undecodable.append(Undecodable(path, topic, log_time, cause))
