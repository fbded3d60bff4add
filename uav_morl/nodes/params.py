"""The nodes' parameters, read from a ROS 2 parameter file (``params/mission.yaml``) and validated at load.

Each node has its section (``sim_node``, ``device_node``, ``scheduler_node``, ``policy_node``) and shares ``/**``.
Relative paths (``scenario``, ``policy``) are relative to the parameter file's folder. Every value is checked
for its type and range at load; a bad one fails naming the node, the key, what is allowed and the value (quoted to
a short prefix).

Every parameter is declared once, with what a ROS 2 parameter descriptor says about it (:func:`param`): its
description, the range it must lie in, and whether it may change while the node runs. The rclpy runtime turns
that into ``ParameterDescriptor``s (``ros2 param describe``); the checks here hold under every runtime, so a value
refused under rclpy is refused over Cyclone DDS too.
"""

import dataclasses
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from msg_adapters.quoting import quote
from uav_morl import UserError
from uav_morl.ros_params import node_parameters
from uav_morl.scenario import PARAMS_DIR

DEFAULT_MISSION_FILE = PARAMS_DIR / "mission.yaml"
INT_MAX = 2**63 - 1                 # a ROS 2 integer parameter is an int64


class NodeParameterError(UserError, ValueError):
    pass


def param(default: Any, about: str, *, low: float | None = None, high: float | None = None, above: bool = False,
          read_only: bool = True, constraints: str = ""):
    """A node parameter: its default, its description, the range ``[low, high]`` it must lie in (numbers; with
    ``above``, ``(low, high]``), and ``read_only`` unless the node can take a new value while it runs;
    ``constraints`` says in words what a ROS 2 range cannot (its ``additional_constraints``, e.g. "> 0")."""
    meta = {"about": about, "low": low, "high": high, "above": above, "read_only": read_only,
            "constraints": constraints}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def declared(cls) -> list[dataclasses.Field]:
    """The parameters a node declares: its dataclass fields, less the loader's own (``node``, ``base_dir``)."""
    return [f for f in dataclasses.fields(cls) if f.metadata]


_KIND_WORDS = {float: "numbers", int: "integers", str: "strings", bool: "true/false values"}


def _type_error(kind, value) -> str | None:
    """Why ``value`` is not of the parameter type ``kind`` (None when it is). Integers pass as floats, as in YAML;
    booleans are not numbers."""
    if typing.get_origin(kind) is list:
        if not isinstance(value, (list, tuple)):
            return f"must be a list of {_KIND_WORDS[typing.get_args(kind)[0]]}"
        item = typing.get_args(kind)[0]
        bad = [v for v in value if _type_error(item, v)]
        return f"must be a list of {_KIND_WORDS[item]}" if bad else None
    if kind is bool:
        return None if isinstance(value, bool) else "must be true or false"
    if isinstance(value, bool):
        return f"must be {'an integer' if kind is int else 'a number' if kind is float else 'a string'}"
    if kind is int:
        return None if isinstance(value, int) else "must be an integer"
    if kind is float:
        return None if isinstance(value, (int, float)) else "must be a number"
    if kind is str:
        return None if isinstance(value, str) else "must be a string"
    return None


NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")


@dataclass(frozen=True)
class NodeParams:
    node: str = ""
    base_dir: str = str(PARAMS_DIR)
    scenario: str = param("scenario.yaml", "Scenario parameter file (DESIGN.md §2), relative to the parameter "
                                           "file's folder")

    def __post_init__(self):
        hints = typing.get_type_hints(type(self))
        for f in declared(type(self)):
            value = getattr(self, f.name)
            why = _type_error(hints[f.name], value)
            if why:
                self.fail(f.name, why)
            low, high, above = f.metadata["low"], f.metadata["high"], f.metadata["above"]
            bounded = low is not None or high is not None
            if bounded and isinstance(value, (int, float)) and not isinstance(value, bool):
                inside_low = low is None or (value > low if above else value >= low)
                if not (math.isfinite(value) and inside_low and (high is None or value <= high)):
                    self.fail(f.name, f"must lie in {'(' if above else '['}{_number(low)}, {_number(high)}]")
        self._paths("scenario")

    def path(self, value: str) -> Path:
        p = Path(value).expanduser()
        return p if p.is_absolute() else Path(self.base_dir) / p

    @property
    def scenario_path(self) -> Path:
        return self.path(self.scenario)

    def fail(self, key: str, why: str) -> None:
        raise NodeParameterError(f"{self.node}: parameter {key!r} {why}, got {quote(getattr(self, key))}")

    def _paths(self, *keys: str, empty: bool = False) -> None:
        for key in keys:
            v = getattr(self, key)
            if not isinstance(v, str) or len(v) > 4096 or not (v or empty) or "\0" in v:
                self.fail(key, "must be a path (a string)" + (", or empty" if empty else ""))


def _number(v) -> str:
    return "…" if v is None else str(v) if isinstance(v, int) else f"{v:g}"


@dataclass(frozen=True)
class SimParams(NodeParams):
    seed: int = param(1_000_000, "Seed of the first mission's placement and shadowing (mission m uses seed + m), "
                                 "as env.reset(seed=...)", low=0, high=INT_MAX)
    missions: int = param(1, "Missions to fly, then the node exits; 0 flies forever", low=0, high=10**9)
    mode: str = param("lockstep", "lockstep: wait for each slot's command and collection (hover after "
                                  "command_timeout); realtime: one slot every 1/rate_hz s, a command that is not "
                                  "there means hover", constraints="lockstep or realtime")
    rate_hz: float = param(10.0, "Real time: slots per second", low=0.0, high=1000.0, above=True, constraints="> 0")
    pace_hz: float = param(0.0, "Lockstep: open at most this many slots per second (0: as fast as the graph "
                                "answers), to watch a mission or to publish a preference while it flies",
                           low=0.0, high=1000.0)
    command_timeout: float = param(0.5, "Lockstep: seconds to wait for the command of a slot before hovering",
                                   low=0.0, high=3600.0, above=True, constraints="> 0")
    startup_timeout: float = param(30.0, "Seconds to wait for the other nodes' first status before starting anyway",
                                   low=0.0, high=3600.0, above=True, constraints="> 0")
    settle: float = param(0.3, "Seconds between hearing the last peer and the first slot (lets DDS finish "
                               "matching)", low=0.0, high=600.0)
    wait_for: list[str] = param(["device_node", "scheduler_node", "policy_node"],
                                "Nodes whose status the simulator waits for before the first mission")
    repeat_seed: bool = param(False, "Every mission flies the placement and shadowing of seed (to compare "
                                     "preferences on one placement)")
    mission_pause: float = param(0.0, "Seconds between the end of a mission and the start of the next (time to "
                                      "publish another preference)", low=0.0, high=3600.0)
    status_every: int = param(10, "Slots between two /mission/status reports (and one at each mission's start and "
                                  "end)", low=1, high=100_000)

    def __post_init__(self):
        super().__post_init__()
        if self.mode not in ("lockstep", "realtime"):
            self.fail("mode", "must be 'lockstep' or 'realtime'")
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
    policy: str = param("policies/mosac_tau/policy.pt", "A MOSAC checkpoint (.pt, served with torch), its ONNX "
                                                        "export (.onnx, with onnxruntime and without torch), or "
                                                        "naive for the Naive rule")
    naive_devices: int = param(6, "N of the Naive rule (devices to visit) when policy is naive", low=1, high=64)
    greedy: bool = param(True, "Act with the most likely valid action (deterministic) rather than sampling "
                               "π(·|s, w)")
    preference: list[float] = param([0.5, 0.5], "[w_data, w_energy] in force until another arrives on "
                                                "/preference or is set here; normalised to sum 1",
                                    read_only=False,
                                    constraints="two finite numbers ≥ 0 with a positive sum")
    seed: int = param(0, "Seed of the policy's sampling (when not greedy)", low=0, high=INT_MAX)
    homing: bool = param(False, "Once every buffer is empty, only the moves toward the destination: the shortest "
                                "route home (a learnt policy only; not in the paper)")
    mission_preferences: list[float] = param([], "The preference each mission starts with, in the order this node "
                                                 "serves them: [w_data, w_energy] pairs in one flat list, the last "
                                                 "pair kept for later missions; /preference still switches in "
                                                 "flight. Empty: the preference in force goes on",
                                             constraints="pairs of finite numbers ≥ 0, each with a positive sum")

    def __post_init__(self):
        super().__post_init__()
        if not _is_preference(self.preference):
            self.fail("preference", "must be two finite non-negative numbers with a positive sum")
        w = self.mission_preferences
        if (not isinstance(w, (list, tuple)) or len(w) % 2 or len(w) > 2 * 1024
                or not all(_is_preference(w[i:i + 2]) for i in range(0, len(w), 2))):
            self.fail("mission_preferences", "must be pairs of finite non-negative numbers, each with a positive "
                                             "sum, in one flat list of at most 1024 pairs")
        self._paths("policy")


def _is_preference(w) -> bool:
    return (isinstance(w, (list, tuple)) and len(w) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
                    for v in w) and sum(w) > 0)


@dataclass(frozen=True)
class RecorderParams(NodeParams):
    path: str = param("bags/mission.mcap", "The MCAP file to write (relative paths: to the working directory)")
    topics: list[str] = param([], "Topics to record; empty: every topic of the graph")
    chunk_size: int = param(65536, "Bytes per compressed chunk: at most this much is lost if the recorder is "
                                   "killed (SIGKILL)", low=1024, high=1 << 30)
    compression: str = param("zstd", "Chunk compression", constraints="zstd, lz4 or none")
    # The recorder is not on the lockstep chain. Measured on 2 cores (benchmarks/bench_bags.py): nice 0 and no
    # batching slow the graph 16 %, nice 5 + 20 ms 10 %, nice 19 + 50 ms 6–8 %, nice 5 + 50 ms 3–4 % (docs/
    # performance.md). At nice 19 under eight busy loops the recorder could not close its bag within 17 s and was
    # killed; at nice 5 it recorded every mission (docs/robustness.md).
    batch_ms: float = param(50.0, "Milliseconds the recorder lets samples gather between takes (keep-all "
                                  "readers: nothing is lost; a SIGKILL loses at most this much beyond the last "
                                  "chunk); 0: take each as it arrives", low=0.0, high=1000.0)
    nice: int = param(5, "Scheduling niceness added to the recorder's process, so that the lockstep chain goes "
                         "first (0: none; 19 starves it on a loaded machine)", low=0, high=19)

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


@dataclass(frozen=True)
class RerunParams(NodeParams):
    save: str = param("", "An .rrd file to write; empty: spawn a Rerun viewer and stream to it")

    def __post_init__(self):
        super().__post_init__()
        self._paths("save", empty=True)


PARAMS = {"sim_node": SimParams, "device_node": DeviceParams, "scheduler_node": SchedulerParams,
          "policy_node": PolicyParams, "recorder_node": RecorderParams,
          "rerun_node": RerunParams}


def params_class(node: str):
    """The parameter dataclass of ``node``; an unknown name fails naming the nodes there are."""
    try:
        return PARAMS[node]
    except KeyError:
        raise NodeParameterError(f"unknown node {node!r}; the nodes are {', '.join(PARAMS)}") from None


def load_node_params(node: str, path: str | Path | None = None, overrides: dict[str, Any] | None = None):
    """The parameters of ``node`` from ``path`` (default ``params/mission.yaml``), then ``overrides``."""
    cls = params_class(node)
    if path is not None and not Path(path).is_file():
        raise NodeParameterError(f"{node}: parameter file not found: {path}")
    path = Path(path) if path is not None else DEFAULT_MISSION_FILE
    values = dict(node_parameters(path, node)) if path.exists() else {}
    values.update(overrides or {})
    known = {f.name for f in declared(cls)}
    unknown = sorted(set(values) - known, key=str)
    if unknown:
        raise NodeParameterError(f"{node}: unknown parameter {quote(unknown[0])} (value {quote(values[unknown[0]])}) "
                                 f"in {path}; known: {', '.join(sorted(known))}")
    return cls(node=node, base_dir=str(path.resolve().parent), **values)
