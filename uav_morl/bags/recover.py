"""``uav-morl bag recover IN OUT``: a bag that a killed recorder left (no summary, no footer, a last chunk cut
short) rewritten into a complete MCAP file that every reader takes — ``rosbags``' AnyReader and ``mcap``'s indexed
reader among them, which refuse the original ("File end magic is invalid").

Everything before the damage is kept as it was: the header's profile and library, every schema and channel (with
its metadata, ``offered_qos_profiles`` included), every message's bytes, times and sequence number, metadata and
attachments; messages are not decoded, so one that does not decode is carried over too (the readers skip it).
What lies after the damage is lost. The output is written beside ``OUT`` and moved into place once complete.
"""

import os
from pathlib import Path

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from uav_morl import UserError
from uav_morl.bags.reader import MAX_CHUNK_BYTES, walk


class RecoverError(UserError, ValueError):
    """A bag that cannot be recovered (not an MCAP file at all, or OUT is IN)."""


def recover(source: str | Path, target: str | Path, max_chunk_bytes: int = MAX_CHUNK_BYTES) -> dict:
    """Rewrite ``source`` up to its damage into ``target``; returns ``messages``, ``channels``, ``dropped``
    (messages on a channel no record declared) and ``damage`` (the :class:`BagDamage`, or None for a complete
    bag)."""
    source, target = Path(source), Path(target)
    if not source.is_file():
        raise FileNotFoundError(f"bag not found: {source}")
    if target.exists() and os.path.samefile(source, target):
        raise RecoverError(f"uav-morl bag recover: OUT must be another file than IN ({source})")
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(f".{target.name}.{os.getpid()}.partial")
    damage: list = []
    counts = {"messages": 0, "channels": 0, "dropped": 0}
    try:
        with open(partial, "wb") as fh:
            writer = None
            schemas: dict[int, int] = {0: 0}
            channels: dict[int, int] = {}
            for record in walk(source, max_chunk_bytes, damage):
                if writer is None:
                    profile, library = (record.profile, record.library) if isinstance(record, Header) else ("", "")
                    writer = Writer(fh, compression=CompressionType.ZSTD)
                    writer.start(profile=profile, library=library or "uav_morl (recovered)")
                if isinstance(record, Schema) and record.id not in schemas:
                    schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                elif isinstance(record, Channel) and record.id not in channels:
                    if record.schema_id not in schemas:
                        continue                              # its schema never came: its messages are dropped
                    channels[record.id] = writer.register_channel(record.topic, record.message_encoding,
                                                                  schemas[record.schema_id], record.metadata)
                    counts["channels"] += 1
                elif isinstance(record, Message):
                    if record.channel_id not in channels:
                        counts["dropped"] += 1
                        continue
                    writer.add_message(channels[record.channel_id], log_time=record.log_time, data=record.data,
                                       publish_time=record.publish_time, sequence=record.sequence)
                    counts["messages"] += 1
                elif isinstance(record, Metadata):
                    writer.add_metadata(record.name, record.metadata)
                elif isinstance(record, Attachment):
                    writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                          record.data)
            if writer is None:
                raise RecoverError(f"{source}: nothing to recover ({damage[0].cause if damage else 'no records'})")
            writer.finish()
        os.replace(partial, target)
    finally:
        partial.unlink(missing_ok=True)
    return {**counts, "damage": damage[0] if damage else None}
