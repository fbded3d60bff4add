"""A hostile probe of the graph that knows the wire, not the project: CDR bytes written by hand with ``struct``,
and a Cyclone DDS participant whose IdlStructs are written here from the ROS 2 message definitions.

Nothing here imports the project's message code (``msg_adapters``): the probe sends what any participant on the
domain could send — well-formed messages, strings that are not UTF-8, truncated CDR, another type's bytes — and
reads ``/mission/transition`` and ``/mission/status`` with its own decoder, so what it sees does not depend on the
code under test.
"""

import os
import struct
import time
from dataclasses import dataclass, field

ENCAPSULATION = b"\x00\x01\x00\x00"          # CDR, little endian (XCDR1)
NOT_UTF8 = b"\xff\xfe\xc3("                  # no UTF-8 decoder accepts these bytes
LOOPBACK = ("<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
            "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
            "<MaxAutoParticipantIndex>100</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers>"
            "</Discovery></Domain></CycloneDDS>")


class Cdr:
    """XCDR1 little-endian writer: each primitive aligned to its size (8 at most) from the payload's start."""

    def __init__(self):
        self.buf = bytearray()

    def _put(self, fmt: str, value, size: int) -> "Cdr":
        self.buf += b"\0" * (-len(self.buf) % size)
        self.buf += struct.pack("<" + fmt, value)
        return self

    def u8(self, v): return self._put("B", v, 1)
    def u32(self, v): return self._put("I", v, 4)
    def i32(self, v): return self._put("i", v, 4)
    def f32(self, v): return self._put("f", v, 4)
    def f64(self, v): return self._put("d", v, 8)

    def string(self, raw: bytes) -> "Cdr":
        self.u32(len(raw) + 1)
        self.buf += raw + b"\0"
        return self

    def header(self, sec: int, frame: bytes = b"map", nanosec: int = 0) -> "Cdr":
        return self.i32(sec).u32(nanosec).string(frame)

    def pose(self, x: float, y: float, z: float) -> "Cdr":
        for v in (x, y, z, 0.0, 0.0, 0.0, 1.0):
            self.f64(v)
        return self

    def cdr(self) -> bytes:
        return ENCAPSULATION + bytes(self.buf)


# ---- messages of the graph's topics, by hand --------------------------------------------------------------------
def string_msg(data: bytes) -> bytes:
    return Cdr().string(data).cdr()


def multi_array(dims: list[tuple[bytes, int, int]], data: list[float], kind: str = "f8") -> bytes:
    c = Cdr().u32(len(dims))
    for label, size, stride in dims:
        c.string(label).u32(size).u32(stride)
    c.u32(0).u32(len(data))                              # data_offset, then the sequence's length
    put = c.f64 if kind == "f8" else c.f32
    for v in data:
        put(v)
    return c.cdr()


def device_array(values: list[float], slot: int, label: bytes | None = None) -> bytes:
    k = len(values)
    return multi_array([(label if label is not None else b"slot=%d" % slot, 1, k), (b"device", k, 1)], values)


def preference(values: list[float], label: bytes = b"objective") -> bytes:
    return multi_array([(label, len(values), len(values))], values, "f4")


def pose_stamped(sec: int, x: float, y: float, z: float = 60.0, frame: bytes = b"map") -> bytes:
    return Cdr().header(sec, frame).pose(x, y, z).cdr()


def battery(sec: int, charge: float, capacity: float = 100.0, frame: bytes = b"map", location: bytes = b"uav") -> bytes:
    c = Cdr().header(sec, frame)
    for v in (float("nan"), float("nan"), float("nan"), charge, capacity, capacity, charge / capacity):
        c.f32(v)
    c.u8(2).u8(0).u8(0).u8(1)                            # status discharging, health, technology, present
    c.u32(0).u32(0)                                      # cell voltages, cell temperatures
    return c.string(location).string(b"uav_morl").cdr()


def pose_array(sec: int, points: list[tuple[float, float]], frame: bytes = b"map") -> bytes:
    c = Cdr().header(sec, frame).u32(len(points))
    for x, y in points:
        c.pose(x, y, 0.0)
    return c.cdr()


def diagnostic_array(sec: int, statuses: list[tuple[int, bytes, bytes, list[tuple[bytes, bytes]]]]) -> bytes:
    c = Cdr().header(sec, b"").u32(len(statuses))
    for level, name, message, values in statuses:
        c.u8(level).string(name).string(message).string(b"uav_morl").u32(len(values))
        for key, value in values:
            c.string(key).string(value)
    return c.cdr()


def truncated(cdr: bytes) -> bytes:
    """The first half of a message: a sequence or string whose length promises more than there is."""
    return cdr[: max(len(cdr) // 2, 6)]


# ---- what to send on each topic a node subscribes to ---------------------------------------------------------
TYPE_OF = {"/uav/pose": "PoseStamped", "/uav/battery": "BatteryState", "/uav/cmd": "String",
           "/channel/snr": "Float64MultiArray", "/devices/positions": "PoseArray",
           "/devices/buffers": "Float64MultiArray", "/devices/collected": "Float64MultiArray",
           "/scheduler/grant": "String", "/preference": "Float32MultiArray", "/mission/status": "DiagnosticArray",
           "/mission/transition": "Float64MultiArray"}
LATCHED = {"/devices/positions", "/mission/status"}
SUBSCRIBERS = {"/uav/pose": ["policy_node"], "/uav/battery": ["policy_node"], "/uav/cmd": ["sim_node"],
               "/channel/snr": ["policy_node", "scheduler_node"],
               "/devices/positions": ["policy_node", "device_node", "scheduler_node"],
               "/devices/buffers": ["policy_node", "scheduler_node"],
               "/devices/collected": ["policy_node", "sim_node"], "/scheduler/grant": ["device_node"],
               "/preference": ["policy_node"], "/mission/status": ["sim_node"]}
"""Who decodes what the probe sends (DESIGN.md §6's table, and the scheduler's reading of the mission's window)."""


def non_utf8(topic: str, slot: int = 3) -> bytes:
    """A well-formed message of the topic's type with a string that is not UTF-8 where the type has one."""
    return {"/uav/pose": lambda: pose_stamped(slot, 120.0, 200.0, frame=NOT_UTF8),
            "/uav/battery": lambda: battery(slot, 90.0, location=NOT_UTF8),
            "/uav/cmd": lambda: string_msg(b'{"slot": %d, "action": "' % slot + NOT_UTF8 + b'"}'),
            "/channel/snr": lambda: device_array([20.0] * 6, slot, label=b"slot=" + NOT_UTF8),
            "/devices/positions": lambda: pose_array(slot, [(10.0, 10.0)] * 6, frame=NOT_UTF8),
            "/devices/buffers": lambda: device_array([3000.0] * 6, slot, label=NOT_UTF8),
            "/devices/collected": lambda: device_array([0.0] * 6, slot, label=b"slot=%d" % slot + NOT_UTF8),
            "/scheduler/grant": lambda: string_msg(NOT_UTF8),
            "/preference": lambda: preference([0.5, 0.5], label=NOT_UTF8),
            "/mission/status": lambda: diagnostic_array(slot, [(0, b"uav_morl/" + NOT_UTF8, b"ready", [])]),
            }[topic]()


def wrong_typed(topic: str) -> bytes:
    """Another type's bytes: a String on the arrays, poses and status; a PoseStamped on the JSON strings."""
    if TYPE_OF[topic] == "String":
        return pose_stamped(7, 1.0, 2.0)
    if TYPE_OF[topic] == "DiagnosticArray":
        return string_msg(b"\xff" * 3)
    return string_msg(b"not a " + TYPE_OF[topic].encode())


def hostile(topic: str) -> dict[str, bytes]:
    """The three kinds of payload that decoded badly before each runtime refused them."""
    return {"non-utf8": non_utf8(topic), "truncated": truncated(non_utf8(topic).replace(NOT_UTF8, b"abcd")),
            "wrong-typed": wrong_typed(topic)}


def read_transition(payload: bytes) -> dict | None:
    """A ``/mission/transition`` record by its self-describing label (``name`` or ``name:n`` fields), or None."""
    try:
        at = 4
        (ndims,) = struct.unpack_from("<I", payload, at)
        at += 4
        labels = []
        for _ in range(ndims):
            (n,) = struct.unpack_from("<I", payload, at)
            labels.append(payload[at + 4: at + 3 + n].decode())
            at += 4 + n
            at += -(at - 4) % 4
            at += 8                                      # size, stride
        at += 4                                          # data_offset
        (count,) = struct.unpack_from("<I", payload, at)
        at += 4
        at += -(at - 4) % 8
        values = struct.unpack_from(f"<{count}d", payload, at)
    except (struct.error, UnicodeDecodeError):
        return None
    out, i = {}, 0
    for token in labels[0].split() if labels else []:
        name, _, n = token.partition(":")
        n = int(n or 1)
        out[name] = values[i] if n == 1 and not _ else list(values[i:i + n])
        i += n
    return out


# ---- a Cyclone DDS participant with its own IdlStructs -------------------------------------------------------
def dds_types():
    """The IdlStructs of the graph's topic types, from the ROS 2 definitions (``@final``, ROS 2 type names)."""
    from cyclonedds.idl import IdlStruct, types
    from cyclonedds.idl.annotations import final

    def ros(name):
        package, msg = name.split("/")
        return f"{package}::msg::dds_::{msg}_"

    @dataclass
    @final
    class Time(IdlStruct, typename=ros("builtin_interfaces/Time")):
        sec: types.int32 = 0
        nanosec: types.uint32 = 0

    @dataclass
    @final
    class Header(IdlStruct, typename=ros("std_msgs/Header")):
        stamp: Time = field(default_factory=Time)
        frame_id: str = ""

    @dataclass
    @final
    class String(IdlStruct, typename=ros("std_msgs/String")):
        data: str = ""

    @dataclass
    @final
    class MultiArrayDimension(IdlStruct, typename=ros("std_msgs/MultiArrayDimension")):
        label: str = ""
        size: types.uint32 = 0
        stride: types.uint32 = 0

    @dataclass
    @final
    class MultiArrayLayout(IdlStruct, typename=ros("std_msgs/MultiArrayLayout")):
        dim: types.sequence[MultiArrayDimension] = field(default_factory=list)
        data_offset: types.uint32 = 0

    @dataclass
    @final
    class Float32MultiArray(IdlStruct, typename=ros("std_msgs/Float32MultiArray")):
        layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
        data: types.sequence[types.float32] = field(default_factory=list)

    @dataclass
    @final
    class Float64MultiArray(IdlStruct, typename=ros("std_msgs/Float64MultiArray")):
        layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
        data: types.sequence[types.float64] = field(default_factory=list)

    @dataclass
    @final
    class Point(IdlStruct, typename=ros("geometry_msgs/Point")):
        x: types.float64 = 0.0
        y: types.float64 = 0.0
        z: types.float64 = 0.0

    @dataclass
    @final
    class Quaternion(IdlStruct, typename=ros("geometry_msgs/Quaternion")):
        x: types.float64 = 0.0
        y: types.float64 = 0.0
        z: types.float64 = 0.0
        w: types.float64 = 1.0

    @dataclass
    @final
    class Pose(IdlStruct, typename=ros("geometry_msgs/Pose")):
        position: Point = field(default_factory=Point)
        orientation: Quaternion = field(default_factory=Quaternion)

    @dataclass
    @final
    class PoseStamped(IdlStruct, typename=ros("geometry_msgs/PoseStamped")):
        header: Header = field(default_factory=Header)
        pose: Pose = field(default_factory=Pose)

    @dataclass
    @final
    class PoseArray(IdlStruct, typename=ros("geometry_msgs/PoseArray")):
        header: Header = field(default_factory=Header)
        poses: types.sequence[Pose] = field(default_factory=list)

    @dataclass
    @final
    class BatteryState(IdlStruct, typename=ros("sensor_msgs/BatteryState")):
        header: Header = field(default_factory=Header)
        voltage: types.float32 = 0.0
        temperature: types.float32 = 0.0
        current: types.float32 = 0.0
        charge: types.float32 = 0.0
        capacity: types.float32 = 0.0
        design_capacity: types.float32 = 0.0
        percentage: types.float32 = 0.0
        power_supply_status: types.uint8 = 0
        power_supply_health: types.uint8 = 0
        power_supply_technology: types.uint8 = 0
        present: bool = False
        cell_voltage: types.sequence[types.float32] = field(default_factory=list)
        cell_temperature: types.sequence[types.float32] = field(default_factory=list)
        location: str = ""
        serial_number: str = ""

    @dataclass
    @final
    class KeyValue(IdlStruct, typename=ros("diagnostic_msgs/KeyValue")):
        key: str = ""
        value: str = ""

    @dataclass
    @final
    class DiagnosticStatus(IdlStruct, typename=ros("diagnostic_msgs/DiagnosticStatus")):
        level: types.byte = 0
        name: str = ""
        message: str = ""
        hardware_id: str = ""
        values: types.sequence[KeyValue] = field(default_factory=list)

    @dataclass
    @final
    class DiagnosticArray(IdlStruct, typename=ros("diagnostic_msgs/DiagnosticArray")):
        header: Header = field(default_factory=Header)
        status: types.sequence[DiagnosticStatus] = field(default_factory=list)

    return {"String": String, "Float32MultiArray": Float32MultiArray, "Float64MultiArray": Float64MultiArray,
            "PoseStamped": PoseStamped, "PoseArray": PoseArray, "BatteryState": BatteryState,
            "DiagnosticArray": DiagnosticArray}


class DdsProbe:
    """Writes raw CDR bytes on the graph's DDS topics (``rt/<name>``, ROS 2 QoS) and reads raw samples back."""

    def __init__(self, domain: int):
        from cyclonedds.domain import DomainParticipant
        os.environ.setdefault("CYCLONEDDS_URI", LOOPBACK)    # as the graph's nodes: loopback only
        self.types = dds_types()
        self.dp = DomainParticipant(domain)
        self.topics, self.writers, self.readers = {}, {}, {}

    def _qos(self, topic: str, writer: bool):
        from cyclonedds.qos import Policy, Qos
        from cyclonedds.util import duration
        latched = topic in LATCHED
        # its readers keep every sample until taken, as the project's lossless readers do: a reader that kept the
        # last 16 lost transitions whenever the test process was not scheduled for 16 slots (a loaded CI machine)
        return Qos(Policy.Reliability.Reliable(duration(infinite=True)),
                   Policy.Durability.TransientLocal if latched else Policy.Durability.Volatile,
                   Policy.History.KeepLast(16 if latched else 10) if writer else Policy.History.KeepAll)

    def _topic(self, topic: str):
        from cyclonedds.topic import Topic
        if topic not in self.topics:
            self.topics[topic] = Topic(self.dp, "rt" + topic, self.types[TYPE_OF[topic]])
        return self.topics[topic]

    def writer(self, topic: str):
        from cyclonedds.pub import DataWriter
        if topic not in self.writers:
            self.writers[topic] = DataWriter(self.dp, self._topic(topic), qos=self._qos(topic, True))
        return self.writers[topic]

    def reader(self, topic: str):
        from cyclonedds.sub import DataReader
        if topic not in self.readers:
            self.readers[topic] = DataReader(self.dp, self._topic(topic), qos=self._qos(topic, False))
        return self.readers[topic]

    def matched(self, topic: str) -> int:
        for _ in range(8):          # cyclonedds-python indexes past its list when a reader matches meanwhile
            try:
                return len(self.writer(topic).get_matched_subscriptions())
            except IndexError:
                continue
        return len(self.writer(topic).get_matched_subscriptions())

    def send(self, topic: str, cdr: bytes) -> bool:
        """The bytes as they are (padded to 4, as DDS requires), no serialiser in between. False when Cyclone
        refused to send them: its writer checks the CDR's framing (lengths, bounds) against the type, so this
        probe cannot put truncated CDR on the wire (the nodes' guard against it is exercised on the in-process
        bus) — strings that are not UTF-8 pass that check and reach the readers."""
        from cyclonedds._clayer import ddspy_write
        cdr = cdr.ljust((len(cdr) + 3) & ~3, b"\0")
        return ddspy_write(self.writer(topic)._ref, cdr) >= 0

    def take(self, topic: str) -> list[bytes]:
        """Raw samples (not decoded: the probe's own hostile ones are among them on /mission/status)."""
        from cyclonedds._clayer import ddspy_take
        from cyclonedds.core import InstanceState, SampleState, ViewState
        samples = []
        while True:             # every sample waiting, 256 a take
            got = ddspy_take(self.reader(topic)._ref, SampleState.Any | ViewState.Any | InstanceState.Any, 256)
            got = [] if isinstance(got, int) else got
            samples += [bytes(data) for data, info in got if info.valid_data]
            if len(got) < 256:
                return samples

    def statuses(self, payloads: list[bytes]) -> list[dict]:
        """``{"name", "message", key: value}`` of every status that decodes (the probe's own bad ones do not)."""
        cls = self.types["DiagnosticArray"]
        out = []
        for payload in payloads:
            try:
                msg = cls.deserialize(payload)
            except Exception:
                continue
            out += [{"name": s.name, "message": s.message, **{kv.key: kv.value for kv in s.values}} for s in msg.status]
        return out

    def close(self):
        time.sleep(0.1)
