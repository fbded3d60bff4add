"""Between the simulator's numpy state and the graph's messages (DESIGN.md §6), in both directions.

**Slot tags.** One slot is one exchange (SNR → grant → collected → command → next pose). Every message of a slot
says which slot it belongs to, so a node never pairs the pose of one slot with the SNRs of another:

* stamped messages (PoseStamped, BatteryState, PoseArray, Path) carry the sim time ``slot × Δt`` in
  ``header.stamp``; the slot counter runs on across missions, like a ROS clock;
* per-device arrays (``/channel/snr``, ``/devices/buffers``, ``/devices/collected``) are 1 × K arrays whose outer
  dimension is labelled ``slot=<n>`` and whose inner one is labelled ``device``;
* the graph's own commands (``/uav/cmd``, ``/scheduler/grant``, ``/mission/transition``) are JSON objects in a
  ``std_msgs/String``, self-describing and typed by hand from ``ros2 topic pub`` if need be; floats are written
  with ``repr``, so they cross the wire bit for bit.

Per-device arrays are ``Float64MultiArray`` rather than the Float32 the design suggests: the Shannon rate of a
float32-rounded SNR differs in the 7th digit, and the graph must be the training MDP bit for bit.

Every ``parse_*`` function raises :class:`MalformedMessage` naming what is wrong, with values quoted to a short
prefix (:func:`msg_adapters.quoting.quote`: a refused message may be megabytes); nodes count and log those.
"""

import json
import math

import numpy as np

from msg_adapters.builtin_interfaces import Time
from msg_adapters.geometry_msgs import Point, Pose, PoseArray, PoseStamped
from msg_adapters.quoting import quote
from msg_adapters.sensor_msgs import BatteryState
from msg_adapters.std_msgs import (Float32MultiArray, Float64MultiArray, Header, MultiArrayDimension,
                                   MultiArrayLayout, String)

FRAME = "map"
MAX_JSON_CHARS = 4096
"""The graph's JSON messages (commands, grants) are ~100 characters; a longer one is refused unparsed."""


class MalformedMessage(ValueError):
    """A message that cannot be used; the text says which field and value, ``kind`` (optional) which check
    failed, for logs that report each kind once."""

    def __init__(self, text: str, kind: str = ""):
        super().__init__(text)
        self.kind = kind


# ---- time and slots ----------------------------------------------------------------------------------------
def header(slot: int, slot_seconds: float) -> Header:
    return Header(Time.from_seconds(slot * slot_seconds), FRAME)


def slot_of(msg_header: Header, slot_seconds: float) -> int:
    return int(round(msg_header.stamp.seconds() / slot_seconds))


# ---- per-device arrays ---------------------------------------------------------------------------------------
def device_array(values, slot: int) -> Float64MultiArray:
    values = [float(v) for v in values]
    k = len(values)
    layout = MultiArrayLayout([MultiArrayDimension(f"slot={slot}", 1, k), MultiArrayDimension("device", k, 1)], 0)
    return Float64MultiArray(layout, values)


def parse_device_array(msg: Float64MultiArray, num_devices: int | None = None,
                       non_negative: bool = False) -> tuple[int, np.ndarray]:
    """(slot, values) of a per-device array; ``num_devices`` checks the length, ``non_negative`` the sign (data
    amounts; SNRs in dB may be negative). Non-finite values are always refused."""
    dims = msg.layout.dim
    if not dims or not dims[0].label.startswith("slot="):
        raise MalformedMessage(f"per-device array without a 'slot=<n>' dimension (first label "
                               f"{quote(dims[0].label) if dims else 'none'})")
    digits = dims[0].label[5:]
    if not (digits.isascii() and digits.isdigit() and len(digits) <= 12):
        raise MalformedMessage(f"per-device array with slot label {quote(dims[0].label)}: expected slot=<n>, n a "
                               f"non-negative integer")
    slot = int(digits)
    if num_devices is not None and len(msg.data) != num_devices:
        raise MalformedMessage(f"per-device array of slot {slot} holds {len(msg.data):,} values, expected "
                               f"{num_devices}")
    values = np.asarray(msg.data, dtype=np.float64)
    if not np.all(np.isfinite(values)):
        raise MalformedMessage(f"per-device array of slot {slot} holds non-finite values: {quote(values)}")
    if non_negative and np.any(values < 0):
        raise MalformedMessage(f"per-device array of slot {slot} holds negative amounts: {quote(values)}")
    return slot, values


# ---- UAV -----------------------------------------------------------------------------------------------------
def uav_pose(x: float, y: float, z: float, slot: int, slot_seconds: float) -> PoseStamped:
    return PoseStamped(header(slot, slot_seconds), Pose(Point(float(x), float(y), float(z))))


def battery_state(charge: float, capacity: float, slot: int, slot_seconds: float) -> BatteryState:
    return BatteryState(header(slot, slot_seconds), voltage=math.nan, temperature=math.nan, current=math.nan,
                        charge=float(charge), capacity=float(capacity), design_capacity=float(capacity),
                        percentage=float(charge / capacity),
                        power_supply_status=BatteryState.POWER_SUPPLY_STATUS_DISCHARGING, present=True,
                        location="uav", serial_number="uav_morl")


def device_poses(device_xy: np.ndarray, slot: int, slot_seconds: float) -> PoseArray:
    return PoseArray(header(slot, slot_seconds), [Pose(Point(float(x), float(y), 0.0)) for x, y in device_xy])


def parse_device_poses(msg: PoseArray) -> np.ndarray:
    if not msg.poses:
        raise MalformedMessage("device positions: an empty PoseArray")
    xy = np.array([(p.position.x, p.position.y) for p in msg.poses], dtype=np.float64)
    if not np.all(np.isfinite(xy)):
        raise MalformedMessage(f"device positions: non-finite coordinates {quote(xy)}")
    return xy


# ---- preference ----------------------------------------------------------------------------------------------
def preference_message(weights) -> Float32MultiArray:
    values = [float(v) for v in weights]
    return Float32MultiArray(MultiArrayLayout([MultiArrayDimension("objective", len(values), len(values))], 0),
                             values)


def parse_preference(msg: Float32MultiArray, num_objectives: int = 2) -> np.ndarray:
    """``[w_data, w_energy]``: finite, non-negative, positive sum; returned normalised (DESIGN.md §6)."""
    if len(msg.data) != num_objectives:             # before any conversion: a refused one may be megabytes
        raise MalformedMessage(f"preference must hold {num_objectives} numbers [w_data, w_energy], got "
                               f"{len(msg.data):,}: {quote(msg.data)}", "length")
    w = np.asarray(msg.data, dtype=np.float64)
    if not np.all(np.isfinite(w)):
        raise MalformedMessage(f"preference must be finite, got {quote(msg.data)}", "non-finite")
    if np.any(w < 0):
        raise MalformedMessage(f"preference must be non-negative, got {quote(msg.data)}", "negative")
    if w.sum() <= 0:
        raise MalformedMessage(f"preference must have a positive sum, got {quote(msg.data)}", "zero sum")
    return w / w.sum()


# ---- JSON messages -------------------------------------------------------------------------------------------
def json_message(**fields) -> String:
    return String(json.dumps(fields, separators=(",", ":"), allow_nan=True))


def parse_json(msg: String, required: tuple[str, ...], what: str) -> dict:
    if len(msg.data) > MAX_JSON_CHARS:
        raise MalformedMessage(f"{what}: {len(msg.data):,} characters, at most {MAX_JSON_CHARS:,}: "
                               f"{quote(msg.data)}")
    try:
        fields = json.loads(msg.data)
    except (json.JSONDecodeError, RecursionError, ValueError) as err:
        raise MalformedMessage(f"{what}: not JSON ({quote(str(err))}): {quote(msg.data)}") from None
    if not isinstance(fields, dict):
        raise MalformedMessage(f"{what}: expected a JSON object, got {quote(msg.data)}")
    missing = [k for k in required if k not in fields]
    if missing:
        raise MalformedMessage(f"{what}: missing {', '.join(missing)} in {quote(msg.data)}")
    return fields


def parse_int(fields: dict, key: str, what: str) -> int:
    value = fields[key]
    if isinstance(value, bool) or not isinstance(value, int) or not -2**63 <= value < 2**63:
        raise MalformedMessage(f"{what}: {key!r} must be an integer, got {quote(value)}")
    return value
