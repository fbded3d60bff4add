"""The graph's topics: name → message type and durability, one table for every node and runtime (DESIGN.md §6).

``latched`` topics are transient local (keep last 1 per writer) — a viewer or a restarted node that joins
late still gets them; every other topic is reliable and volatile, as rclpy's default QoS, but its writers keep
every sample not yet acknowledged (:func:`writer_depth`).

Departures from DESIGN.md §6, and why: per-device arrays are Float64 (bit-exact Shannon rates, see
:mod:`msg_adapters.conversions`); ``/uav/cmd`` and ``/scheduler/grant`` are JSON in a ``std_msgs/String``
(self-describing, typeable by hand); ``/mission/transition`` is added: the simulator's account of each slot (action
asked and applied, refusal, vector reward, next mask, episode end), which the recorder needs to rebuild transitions
exactly, as a ``std_msgs/Float64MultiArray`` record whose layout's dimension label names the fields
(:mod:`msg_adapters.transition`); ``/mission/status`` is transient local so the simulator sees the other nodes'
"ready" even when it starts after them.
"""

from typing import NamedTuple

from msg_adapters.diagnostic_msgs import DiagnosticArray
from msg_adapters.geometry_msgs import PoseArray, PoseStamped
from msg_adapters.nav_msgs import Path
from msg_adapters.sensor_msgs import BatteryState
from msg_adapters.std_msgs import Float32MultiArray, Float64MultiArray, String
from msg_adapters.visualization_msgs import MarkerArray


class Topic(NamedTuple):
    type: type
    latched: bool
    about: str
    acked_before_replaced: bool = False
    """A latched topic whose every sample a recorder needs (a mission's device positions): its writer replaces a
    sample only once every reader has acknowledged it (at most ``runtime.ending.ACK_SECONDS``). A latched writer
    keeps one sample, so a recorder that lagged by a mission would otherwise never receive that mission's start."""


UAV_POSE = "/uav/pose"
UAV_BATTERY = "/uav/battery"
UAV_PATH = "/uav/path"
UAV_CMD = "/uav/cmd"
CHANNEL_SNR = "/channel/snr"
DEVICE_POSITIONS = "/devices/positions"
DEVICE_BUFFERS = "/devices/buffers"
DEVICE_COLLECTED = "/devices/collected"
GRANT = "/scheduler/grant"
PREFERENCE = "/preference"
STATUS = "/mission/status"
TRANSITION = "/mission/transition"
MARKERS = "/world/markers"

TOPICS: dict[str, Topic] = {
    UAV_POSE: Topic(PoseStamped, False, "UAV position at the start of the slot (stamp = slot × Δt)"),
    UAV_BATTERY: Topic(BatteryState, False, "remaining battery (charge, capacity b0) at the start of the slot"),
    UAV_PATH: Topic(Path, False, "the mission's positions so far"),
    UAV_CMD: Topic(String, False, 'JSON {"slot", "action" (0 hover, 1 N, 2 W, 3 S, 4 E), "preference", ...}'),
    CHANNEL_SNR: Topic(Float64MultiArray, False, "SNR (dB) of each device's link in the slot"),
    DEVICE_POSITIONS: Topic(PoseArray, True, "device positions on the ground (stamp = the mission's first slot)",
                            acked_before_replaced=True),
    DEVICE_BUFFERS: Topic(Float64MultiArray, False, "data each device holds at the start of the slot"),
    DEVICE_COLLECTED: Topic(Float64MultiArray, False, "data each device delivered in the slot"),
    GRANT: Topic(String, False, 'JSON {"slot", "device" (−1: none), "rate", "snr_db"}'),
    PREFERENCE: Topic(Float32MultiArray, False, "[w_data, w_energy], finite, ≥ 0, positive sum"),
    STATUS: Topic(DiagnosticArray, True, "each node's diagnostics (counters, refusals, mission progress)"),
    TRANSITION: Topic(Float64MultiArray, False, "record of the slot (fields named in layout.dim): action asked/applied, "
                                                "reward, masks, next position and SNRs, end"),
    MARKERS: Topic(MarkerArray, True, "buildings, devices, start and destination for RViz"),
}


MAX_SAMPLE_BYTES = 64 * 1024
"""The largest sample a node decodes. The graph's messages that nodes read are small (a 64-device transition record
is 1.8 KB, a status under 1 KB); a larger one is refused undecoded, so that a 4 MB array costs its receiver no
slot. A recorder takes the bytes as they are, whatever their size."""


# ---- history depths, one rule for every runtime ----------------------------------------------------------------
READER_DEPTH = 10                 # rclpy's default: a node that reads a topic wants its latest samples
LATCHED_READER_DEPTH = 32
"""A reader of a latched topic keeps more than one sample: on a keyless topic its history is shared by every
writer, and a late joiner receives each writer's latched sample at once (the status of every node, say)."""


def writer_depth(topic: str) -> int | None:
    """Samples a writer keeps: a latched one its last (what a late joiner gets); any other all it has not had
    acknowledged (keep-all). rclpy's default is keep last 10, and a reliable keep-last writer drops unacknowledged
    samples beyond its depth: a recorder that the machine left unscheduled for a while lost those it had not
    received, and its bag that mission (a 4 s SIGSTOP lost 75 of 321 transitions, over Cyclone DDS). A keep-all
    writer instead waits, for at most the 10 s lease after which DDS drops an unresponsive reader. History is not
    matched between endpoints: ROS 2 peers see rclpy's QoS."""
    return 1 if TOPICS[topic].latched else None


def reader_depth(topic: str, lossless: bool = False) -> int | None:
    """Samples a subscription keeps until taken; None: all of them (keep-all, the writer waits)."""
    if lossless:
        return None
    return LATCHED_READER_DEPTH if TOPICS[topic].latched else READER_DEPTH
