"""A rosbag2-compatible MCAP writer for many messages at once: what ``uav-morl collect`` writes with.

The ``mcap`` package's :class:`~mcap.writer.Writer` takes one message per call (≈ 5–10 µs each here), which caps a
writer of six messages a slot near 20 000 slots/s. This one takes *blocks* — N slots of several topics, each topic's
CDR bytes an (N, size) array (:class:`msg_adapters.cdr_template.CdrTemplate`) — and lays the Message records of a
block out with numpy: one row per slot, the topics' records side by side, so the file stays in slot order. Chunks
(zstd), their MessageIndex records and the summary (schemas, channels, Statistics, ChunkIndex, summary offsets)
follow the MCAP spec; every record but the Message and MessageIndex ones is the ``mcap`` package's own, written by
its own code. The file is what :class:`uav_morl.bags.writer.BagWriter` writes — same profile, schemas, channels and
``offered_qos_profiles`` — and is read back by ``mcap``'s reader, ``rosbags`` and Rerun in the tests.

Like :class:`BagWriter`, each finished chunk goes straight to the OS, so a killed ``collect`` leaves a bag readable
up to its last chunk; :meth:`close` writes the summary.
"""

import zlib
from pathlib import Path

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Schema, Statistics,
                          SummaryOffset)

from msg_adapters.schema import ros2msg, ros_name
from uav_morl.bags.writer import LIBRARY, UnbufferedFile, offered_qos_profiles
from msg_adapters.topics import TOPICS

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE_HEADER = np.dtype([("opcode", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                            ("log_time", "<u8"), ("publish_time", "<u8")])      # 31 bytes, then the CDR
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


class BulkBagWriter:
    def __init__(self, path: str | Path, chunk_size: int = 1 << 20, compression: str = "zstd"):
        if compression not in ("zstd", "none"):
            raise ValueError(f"compression must be 'zstd' or 'none', got {compression!r}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.chunk_size, self.compression = int(chunk_size), compression
        self._zstd = zstandard.ZstdCompressor(level=1) if compression == "zstd" else None
        self._file = open(self.path, "wb", buffering=0)
        self._sink = UnbufferedFile(self._file)          # every write straight to the OS, its position counted
        self._schemas: dict[type, Schema] = {}
        self._channels: dict[str, Channel] = {}
        self._sequence: dict[int, int] = {}
        self._counts: dict[int, int] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._pending: list[bytes] = []                 # Message records of the chunk being built
        self._pending_size = 0
        self._index: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []   # channel, log time, offset in chunk
        self.messages = 0
        self.start_time, self.end_time = None, 0
        self.closed = False
        self._write(MAGIC)
        self._records(Header(profile="ros2", library=LIBRARY))

    # --- records ------------------------------------------------------------------------------------------
    def _write(self, data) -> None:
        self._sink.write(data)

    @property
    def _offset(self) -> int:
        return self._sink.tell()

    def _records(self, *records) -> None:
        builder = RecordBuilder()
        for r in records:
            r.write(builder)
        self._write(builder.end())

    def channel(self, topic: str, msg_type: type | None = None) -> int:
        if topic not in self._channels:
            spec = TOPICS.get(topic)
            msg_type = msg_type or spec.type
            if msg_type not in self._schemas:
                self._schemas[msg_type] = Schema(id=len(self._schemas) + 1, name=ros_name(msg_type),
                                                 encoding="ros2msg", data=ros2msg(msg_type).encode())
                self._records(self._schemas[msg_type])
            ch = Channel(id=len(self._channels) + 1, topic=topic, message_encoding="cdr",
                         schema_id=self._schemas[msg_type].id,
                         metadata={"offered_qos_profiles": offered_qos_profiles(bool(spec and spec.latched))})
            self._channels[topic] = ch
            self._sequence[ch.id], self._counts[ch.id] = 0, 0
            self._records(ch)
        return self._channels[topic].id

    # --- messages -----------------------------------------------------------------------------------------
    def write(self, topic: str, msg, log_time_ns: int) -> None:
        """One message (a mission's device positions, its preference)."""
        cdr = np.frombuffer(msg.serialize(), np.uint8)
        self.write_slots(np.array([log_time_ns], np.uint64), [(topic, cdr[None, :], type(msg))])

    def write_slots(self, log_times_ns: np.ndarray, topics: list[tuple[str, np.ndarray, type]]) -> None:
        """N slots at once: ``topics`` is [(topic, (N, size) uint8 CDR, message type)], written slot by slot in
        that order, each message stamped with its slot's log time."""
        times = np.asarray(log_times_ns, np.uint64)
        n = len(times)
        if n == 0:
            return
        widths = [_MESSAGE_HEADER.itemsize + cdr.shape[1] for _, cdr, _ in topics]
        row = np.empty((n, sum(widths)), np.uint8)
        at, columns = 0, []
        for (topic, cdr, msg_type), width in zip(topics, widths):
            if cdr.shape[0] != n:
                raise ValueError(f"{topic}: {cdr.shape[0]} messages for {n} slots")
            ch = self.channel(topic, msg_type)
            head = np.empty(n, _MESSAGE_HEADER)
            head["opcode"], head["length"], head["channel"] = Opcode.MESSAGE, width - 9, ch
            head["sequence"] = self._sequence[ch] + 1 + np.arange(n, dtype=np.uint32)
            head["log_time"], head["publish_time"] = times, times
            self._sequence[ch] += n
            self._counts[ch] += n
            row[:, at:at + _MESSAGE_HEADER.itemsize] = head.view(np.uint8).reshape(n, -1)
            row[:, at + _MESSAGE_HEADER.itemsize:at + width] = cdr
            columns.append((ch, at))
            at += width
        self.messages += n * len(topics)
        self.start_time = int(times.min()) if self.start_time is None else min(self.start_time, int(times.min()))
        self.end_time = max(self.end_time, int(times.max()))
        # whole slots go into the chunk being built; it is written once it holds chunk_size bytes
        per_chunk = max(1, self.chunk_size // row.shape[1])
        for a in range(0, n, per_chunk):
            b = min(n, a + per_chunk)
            base = self._pending_size + np.arange(b - a, dtype=np.uint64) * np.uint64(row.shape[1])
            for ch, col in columns:
                self._index.append((np.full(b - a, ch, np.uint16), times[a:b], base + np.uint64(col)))
            block = row[a:b].tobytes()
            self._pending.append(block)
            self._pending_size += len(block)
            if self._pending_size >= self.chunk_size:
                self._finish_chunk()

    def _finish_chunk(self) -> None:
        if not self._pending:
            return
        data = b"".join(self._pending)
        channel = np.concatenate([c for c, _, _ in self._index])
        times = np.concatenate([t for _, t, _ in self._index])
        offsets = np.concatenate([o for _, _, o in self._index])
        self._pending, self._pending_size, self._index = [], 0, []
        compressed = self._zstd.compress(data) if self._zstd else data
        chunk = Chunk(message_start_time=int(times.min()), message_end_time=int(times.max()),
                      uncompressed_size=len(data), uncompressed_crc=zlib.crc32(data),
                      compression=self.compression if self._zstd else "", data=compressed)
        start = self._offset
        self._records(chunk)
        index_start = self._offset
        index_offsets, parts = {}, []
        at = index_start
        for ch in np.unique(channel):
            pick = channel == ch
            entries = np.empty(int(pick.sum()), _INDEX_ENTRY)
            entries["log_time"], entries["offset"] = times[pick], offsets[pick]
            body = entries.tobytes()
            record = (np.array([Opcode.MESSAGE_INDEX], np.uint8).tobytes()
                      + np.array([2 + 4 + len(body)], "<u8").tobytes() + np.array([ch], "<u2").tobytes()
                      + np.array([len(body)], "<u4").tobytes() + body)
            index_offsets[int(ch)] = at
            at += len(record)
            parts.append(record)
        self._write(b"".join(parts))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=chunk.message_start_time, message_end_time=chunk.message_end_time,
            chunk_start_offset=start, chunk_length=index_start - start, message_index_offsets=index_offsets,
            message_index_length=self._offset - index_start, compression=chunk.compression,
            compressed_size=len(compressed), uncompressed_size=len(data)))

    # --- the end ------------------------------------------------------------------------------------------
    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self._finish_chunk()
        self._records(DataEnd(data_section_crc=0))
        summary_start = self._offset
        groups: list[tuple[int, list]] = [
            (Opcode.SCHEMA, list(self._schemas.values())), (Opcode.CHANNEL, list(self._channels.values())),
            (Opcode.STATISTICS, [Statistics(
                message_count=self.messages, schema_count=len(self._schemas), channel_count=len(self._channels),
                attachment_count=0, metadata_count=0, chunk_count=len(self._chunk_indexes),
                message_start_time=self.start_time or 0, message_end_time=self.end_time,
                channel_message_counts=dict(self._counts))]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes)]
        offsets = []
        for opcode, records in groups:
            if records:
                group_start = self._offset
                self._records(*records)
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=group_start,
                                             group_length=self._offset - group_start))
        summary_offset_start = self._offset
        self._records(*offsets)
        self._records(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                             summary_crc=0))
        self._write(MAGIC)
        self._file.close()

    def __enter__(self) -> "BulkBagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
