"""Messages whose CDR bytes are made by the project rather than by cyclonedds' Python serialiser.

:class:`Encoded` is what a node publishes when it has the bytes already: the runtimes write them as they are (DDS,
rclpy) or decode them (the in-process bus). :class:`PathEncoder` keeps a mission's ``nav_msgs/Path`` as bytes that
grow by one pose a slot: serialising a 150-pose Path anew costs ~6 ms in Python, appending to it ~30 µs.
"""

import struct

from msg_adapters.geometry_msgs import PoseStamped
from msg_adapters.nav_msgs import Path
from msg_adapters.std_msgs import Header


class Encoded:
    """The CDR bytes (with their 4-byte encapsulation header) of a message of ``msg_type``."""

    def __init__(self, msg_type: type, cdr: bytes):
        self.msg_type, self.cdr = msg_type, cdr

    def serialize(self) -> bytes:
        return self.cdr

    def decode(self):
        return self.msg_type.deserialize(self.cdr)


class PathEncoder:
    """``encode(poses)`` = ``Path(poses[-1].header, poses).serialize()``, made from each pose's bytes, cached.

    XCDR1 aligns to the payload's start: in a Path the first pose's float64s follow a 4 mod 8 offset (one pad
    word), every later pose starts 8-aligned and is byte for byte its own serialisation. The first pose comes from
    serialising a one-pose Path, the count is patched; a layout where that reasoning fails (it cannot for
    ``frame_id = "map"``, but headers are data) falls back to the serialiser.
    """

    def __init__(self):
        self._poses: list[PoseStamped] = []
        self._bytes: list[bytes] = []

    def encode(self, poses: list[PoseStamped]) -> Encoded:
        if not poses:
            return Encoded(Path, Path(Header(), []).serialize())
        if len(self._poses) > len(poses) or any(a is not b for a, b in zip(self._poses, poses)):
            self._poses, self._bytes = [], []                      # another mission: start again
        for pose in poses[len(self._poses):]:
            self._poses.append(pose)
            self._bytes.append(pose.serialize()[4:])
        head = Path(poses[-1].header, poses[:1]).serialize()
        count_at = len(poses[-1].header.serialize())         # encapsulation header + outer Header
        aligned = (len(head) - 4) % 8 == 0 and all(len(b) % 8 == 0 for b in self._bytes[1:len(poses)]) \
            and count_at % 4 == 0 and len({p.header.frame_id for p in poses}) == 1
        if not aligned:
            return Encoded(Path, Path(poses[-1].header, list(poses)).serialize())
        head = head[:count_at] + struct.pack("<I", len(poses)) + head[count_at + 4:]
        return Encoded(Path, head + b"".join(self._bytes[1:len(poses)]))
