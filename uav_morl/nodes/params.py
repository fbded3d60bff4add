"""The nodes' parameters, read from a ROS 2 parameter file (``params/mission.yaml``) and validated at load.

Each node has its section (``sim_node``, ``device_node``, ``scheduler_node``, ``policy_node``) and shares ``/**``.
Relative paths (``scenario``, ``policy``) are relative to the parameter file's folder. Every value is checked
for its type and range at load; a bad one fails naming the node, the key, what is allowed and the value (quoted to
a short prefix).
"""

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from msg_adapters.quoting import quote
from uav_morl import UserError
from uav_morl.ros_params import node_parameters
from uav_morl.scenario import PARAMS_DIR

DEFAULT_MISSION_FILE = PARAMS_DIR / "mission.yaml"


class NodeParameterError(UserError, ValueError):
    pass


NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")


@dataclass(frozen=True)
class NodeParams:
    node: str = ""
    base_dir: str = str(PARAMS_DIR)
    scenario: str = "scenario.yaml"
    """Scenario parameter file (DESIGN.md §2)."""

    def path(self, value: str) -> Path:
        p = Path(value).expanduser()
        return p if p.is_absolute() else Path(self.base_dir) / p

    @property
    def scenario_path(self) -> Path:
        return self.path(self.scenario)

    def fail(self, key: str, why: str) -> None:
        raise NodeParameterError(f"{self.node}: parameter {key!r} {why}, got {quote(getattr(self, key))}")

    def __post_init__(self):
        self._paths("scenario")

    def _positive(self, *keys: str, most: float = 1e6) -> None:
        for key in keys:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 < v <= most:
                self.fail(key, f"must be a number in (0, {most:g}]")

    def _between(self, key: str, low: float, high: float) -> None:
        v = getattr(self, key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not low <= v <= high:
            self.fail(key, f"must be a number in [{low:g}, {high:g}]")

    def _integer(self, key: str, low: int, high: int) -> None:
        v = getattr(self, key)
        if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high:
            self.fail(key, f"must be an integer in {low}..{high:,}")

    def _flag(self, key: str) -> None:
        if not isinstance(getattr(self, key), bool):
            self.fail(key, "must be true or false")

    def _paths(self, *keys: str, empty: bool = False) -> None:
        for key in keys:
            v = getattr(self, key)
            if not isinstance(v, str) or len(v) > 4096 or not (v or empty) or "\0" in v:
                self.fail(key, "must be a path (a string)" + (", or empty" if empty else ""))


@dataclass(frozen=True)
class SimParams(NodeParams):
    seed: int = 1_000_000
    """Seed of the first mission's placement and shadowing (mission m uses seed + m), as ``env.reset(seed=...)``."""
    missions: int = 1
    """Missions to fly, then the node exits; 0 flies forever."""
    mode: str = "lockstep"
    """``lockstep``: wait for each slot's command and collection (hover after ``command_timeout``);
    ``realtime``: one slot every 1/``rate_hz`` s, a command that is not there means hover."""
    rate_hz: float = 10.0
    pace_hz: float = 0.0
    """Lockstep: open at most this many slots per second (0: as fast as the graph answers) — to watch a mission,
    or to publish a preference while it flies."""
    command_timeout: float = 0.5
    """Lockstep: seconds to wait for the command of a slot before hovering."""
    startup_timeout: float = 30.0
    """Seconds to wait for the other nodes' first status before starting anyway."""
    settle: float = 0.3
    """Seconds between hearing the last peer and the first slot (lets DDS finish matching)."""
    wait_for: list[str] = field(default_factory=lambda: ["device_node", "scheduler_node", "policy_node"])
    repeat_seed: bool = False
    """Every mission flies the placement and shadowing of ``seed`` (to compare preferences on one placement)."""
    mission_pause: float = 0.0
    """Seconds between the end of a mission and the start of the next (time to publish another preference)."""
    status_every: int = 10
    """Slots between two /mission/status reports (and one at each mission's start and end)."""

    def __post_init__(self):
        super().__post_init__()
        if self.mode not in ("lockstep", "realtime"):
            self.fail("mode", "must be 'lockstep' or 'realtime'")
        self._positive("rate_hz", most=1000.0)
        self._positive("command_timeout", "startup_timeout", most=3600.0)
        self._integer("status_every", 1, 100_000)
        self._flag("repeat_seed")
        self._between("mission_pause", 0.0, 3600.0)
        self._between("settle", 0.0, 600.0)
        self._between("pace_hz", 0.0, 1000.0)
        self._integer("seed", 0, 2 ** 63 - 1)
        self._integer("missions", 0, 10 ** 9)
        if not isinstance(self.wait_for, (list, tuple)) or len(self.wait_for) > 64 \
                or not all(isinstance(n, str) and NODE_NAME.fullmatch(n) for n in self.wait_for):
            self.fail("wait_for", "must be a list of node names (letters, digits, underscores), e.g. "
                                  "[device_node, scheduler_node, policy_node]")


@dataclass(frozen=True)
class DeviceParams(NodeParams):
    pass


@dataclass(frozen=True)
class SchedulerParams(NodeParams):
    pass


@dataclass(frozen=True)
class PolicyParams(NodeParams):
    policy: str = "policies/mosac_tau/policy.pt"
    """A MOSAC checkpoint, or ``naive`` for the Naive rule."""
    naive_devices: int = 6
    """N of the Naive rule (devices to visit) when ``policy`` is ``naive``."""
    greedy: bool = True
    """Act with the most likely valid action (deterministic) rather than sampling π(·|s, w)."""
    preference: list[float] = field(default_factory=lambda: [0.5, 0.5])
    """The preference in force until one arrives on /preference."""
    seed: int = 0

    def __post_init__(self):
        super().__post_init__()
        w = self.preference
        if (not isinstance(w, (list, tuple)) or len(w) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
                           for v in w) or sum(w) <= 0):
            self.fail("preference", "must be two finite non-negative numbers with a positive sum")
        self._flag("greedy")
        self._paths("policy")
        self._integer("naive_devices", 0, 64)
        self._integer("seed", 0, 2 ** 63 - 1)


@dataclass(frozen=True)
class RecorderParams(NodeParams):
    path: str = "bags/mission.mcap"
    """The MCAP file to write (relative paths: to the working directory)."""
    topics: list[str] = field(default_factory=list)
    """Topics to record; empty: every topic of the graph."""
    chunk_size: int = 65536
    """Bytes per compressed chunk: at most this much is lost if the recorder is killed (SIGKILL)."""
    compression: str = "zstd"
    batch_ms: float = 50.0
    """Milliseconds the recorder lets samples gather between takes (keep-all readers: nothing is lost, and a
    SIGKILL loses at most this much beyond the last chunk). One wake-up per message would take CPU from the
    lockstep chain it records; 0: take each as it arrives."""
    nice: int = 19
    """Scheduling niceness added to the recorder's process, DDS threads included: it is not on the lockstep
    chain, so the chain goes first and the recorder takes the idle CPU (0: none). Measured on 2 cores
    (benchmarks/bench_bags.py): nice 0 and no batching slow the graph 16 %, nice 5 + 20 ms 10 %, nice 19 + 50 ms
    6–7 %."""

    def __post_init__(self):
        super().__post_init__()
        from msg_adapters.topics import TOPICS
        self._paths("path")
        if not isinstance(self.topics, (list, tuple)) or not all(isinstance(t, str) for t in self.topics):
            self.fail("topics", f"must be a list of topic names (the graph's are {', '.join(TOPICS)})")
        unknown = [t for t in self.topics if t not in TOPICS]
        if unknown:
            self.fail("topics", f"names unknown topics ({quote(unknown[0])} ...); the graph's are "
                                f"{', '.join(TOPICS)}")
        if self.compression not in ("zstd", "lz4", "none"):
            self.fail("compression", "must be zstd, lz4 or none")
        self._integer("chunk_size", 1024, 1 << 30)
        if isinstance(self.batch_ms, bool) or not (isinstance(self.batch_ms, (int, float)) and 0 <= self.batch_ms <= 1000):
            self.fail("batch_ms", "must lie in [0, 1000]")
        if isinstance(self.nice, bool) or not isinstance(self.nice, int) or not 0 <= self.nice <= 19:
            self.fail("nice", "must be an integer in 0..19")


@dataclass(frozen=True)
class RerunParams(NodeParams):
    save: str = ""
    """An .rrd file to write; empty: spawn a Rerun viewer and stream to it."""

    def __post_init__(self):
        super().__post_init__()
        self._paths("save", empty=True)


PARAMS = {"sim_node": SimParams, "device_node": DeviceParams, "scheduler_node": SchedulerParams,
          "policy_node": PolicyParams, "recorder_node": RecorderParams,
          "rerun_node": RerunParams}


def load_node_params(node: str, path: str | Path | None = None, overrides: dict[str, Any] | None = None):
    """The parameters of ``node`` from ``path`` (default ``params/mission.yaml``), then ``overrides``."""
    cls = PARAMS[node]
    if path is not None and not Path(path).is_file():
        raise NodeParameterError(f"{node}: parameter file not found: {path}")
    path = Path(path) if path is not None else DEFAULT_MISSION_FILE
    values = dict(node_parameters(path, node)) if path.exists() else {}
    values.update(overrides or {})
    known = {f.name for f in dataclasses.fields(cls)}
    allowed = known - {"node", "base_dir"}
    unknown = sorted(set(values) - allowed, key=str)
    if unknown:
        raise NodeParameterError(f"{node}: unknown parameter {quote(unknown[0])} (value {quote(values[unknown[0]])}) "
                                 f"in {path}; known: {', '.join(sorted(allowed))}")
    return cls(node=node, base_dir=str(path.resolve().parent), **values)
