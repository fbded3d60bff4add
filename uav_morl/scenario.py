"""The scenario: every constant of the data-harvesting MDP (DESIGN.md §2, paper Sec. IV-B).

A :class:`Scenario` is immutable and validated on construction, so a bad value fails at load with the key and
the value in the message. It is read from a ROS 2 parameter file (``params/scenario.yaml``), the same file the
nodes read. Lengths are metres, powers dBm, gains dB, data in data units, battery in battery units.
"""

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from msg_adapters.quoting import quote
from uav_morl import UserError
from uav_morl.ros_params import node_parameters

#: Node name whose section (or the ``/**`` wildcard) holds the scenario in a parameter file.
SCENARIO_NODE = "harvest_sim"
PARAMS_DIR = Path(__file__).resolve().parent.parent / "params"
DEFAULT_SCENARIO_FILE = PARAMS_DIR / "scenario.yaml"


class ScenarioError(UserError, ValueError):
    """A scenario parameter with an invalid value; the message names the key and the value."""


RANGES: dict[str, tuple[float, float | str, str]] = {
    "area_x": (0, 5000.0, " m"), "area_y": (0, 5000.0, " m"), "altitude": (0, 1000.0, " m"),
    "step_length": (0, 500.0, " m"), "battery_capacity": (0, 1e6, " battery units"),
    "move_cost": (0, "battery_capacity", " battery units"), "hover_cost": (0, "battery_capacity", " battery units"),
    "num_devices": (1, 64, " devices"), "initial_data": (0, 1e12, " data units"),
    "transmit_power_dbm": (-50.0, 60.0, " dBm"), "noise_power_dbm": (-200.0, 30.0, " dBm"),
    "bandwidth_factor": (0, 1e9, ""), "slot": (0, 3600.0, " s"), "snr_threshold_db": (-50.0, 100.0, " dB"),
    "path_loss_exponent": (1.0, 10.0, ""), "gain_at_1m_db": (-200.0, 0.0, " dB"),
    "shadowing_variance_db2": (0, 100.0, " dB²"), "max_steps": (1, 10_000, " slots"),
}
"""Physical range of every number (low, high — a number or the key it may not exceed — and unit); a lower bound
of 0 means "> 0" except for the variances. params/scenario.yaml states them beside each key. They keep a scenario
physical (a hover may not cost more than the battery holds, noise is not 1e308 dBm) and its tables finite
(``max_steps`` sizes per-episode arrays, the lattice the LoS table)."""
MAX_LATTICE_POINTS = 40_000
"""Lattice points at most (the default scenario has 31 x 41 = 1 271): the LoS table has a row of them per free
city cell."""
_PAIRS = ("start", "destination", "path_loss_exponent", "gain_at_1m_db", "shadowing_variance_db2")
_FROM_ZERO = {"shadowing_variance_db2"}


@dataclass(frozen=True)
class Scenario:
    """Constants of the harvesting mission. Defaults are the paper's scenario (DESIGN.md §2)."""

    area_x: float = 600.0
    """City extent along x (east), m."""
    area_y: float = 800.0
    """City extent along y (north), m."""
    altitude: float = 60.0
    """Flight altitude h, m; must exceed every building."""
    step_length: float = 20.0
    """Step c of the UAV lattice, m."""
    start: tuple[float, float] = (120.0, 200.0)
    """Start p_I (x, y), on the lattice."""
    destination: tuple[float, float] = (520.0, 440.0)
    """Destination p_F (x, y), on the lattice."""
    battery_capacity: float = 100.0
    """b0, battery units."""
    move_cost: float = 1.0
    """Battery spent by a move (eq. 3)."""
    hover_cost: float = 0.5
    """Battery spent by hovering (eq. 3)."""
    num_devices: int = 6
    """K, IoT devices on free ground cells."""
    initial_data: float = 3000.0
    """D0 per device, data units."""
    transmit_power_dbm: float = 36.0
    """P, dBm."""
    noise_power_dbm: float = -60.0
    """N, receiver noise power, dBm."""
    bandwidth_factor: float = 100.0
    """B: data units per slot per bit/s/Hz."""
    slot: float = 1.0
    """Δt, slot duration."""
    snr_threshold_db: float = 15.0
    """Σ, the SNR a device needs to be served (communication range), dB."""
    path_loss_exponent: tuple[float, float] = (2.5, 3.04)
    """α for (LoS, NLoS)."""
    gain_at_1m_db: tuple[float, float] = (-30.0, -35.0)
    """β for (LoS, NLoS), dB."""
    shadowing_variance_db2: tuple[float, float] = (2.0, 5.0)
    """σ² of the log-normal shadowing for (LoS, NLoS), dB²."""
    max_steps: int = 200
    """Truncation cap; b0 / hover_cost is the most hovering the battery allows."""
    city_file: str = "city.npz"
    """City height map, relative to the parameter file's folder (or absolute)."""
    base_dir: str = str(PARAMS_DIR)
    """Folder that relative paths are resolved against (not a parameter)."""

    def __post_init__(self) -> None:
        for key in _PAIRS:
            value = getattr(self, key)
            if not isinstance(value, (list, tuple)) or len(value) != 2 or not all(_is_number(v) for v in value):
                raise ScenarioError(f"scenario parameter {key!r} must be a pair of numbers, got {quote(value)}")
            object.__setattr__(self, key, (float(value[0]), float(value[1])))
        for f in dataclasses.fields(self):
            key, value = f.name, getattr(self, f.name)
            if key in ("city_file", "base_dir"):
                if not isinstance(value, str) or not value or len(value) > 4096:
                    raise ScenarioError(f"scenario parameter {key!r} must be a path (a non-empty string), got "
                                        f"{quote(value)}")
                continue
            numbers = value if isinstance(value, tuple) else (value,)
            if not all(_is_number(v) for v in numbers):
                raise ScenarioError(f"scenario parameter {key!r} must be a number, got {quote(value)}")
            if not all(math.isfinite(v) for v in numbers):
                raise ScenarioError(f"scenario parameter {key!r} must be finite numbers, got {quote(value)}")
        self._validate()

    def _validate(self) -> None:
        for key in ("num_devices", "max_steps"):
            value = getattr(self, key)
            if int(value) != value or value <= 0:
                raise ScenarioError(f"scenario parameter {key!r} must be a positive integer, got {quote(value)}")
        for key, (low, high, unit) in RANGES.items():
            high = self.battery_capacity if high == "battery_capacity" else high
            for v in (getattr(self, key) if key in _PAIRS else (getattr(self, key),)):
                if low == 0 and key not in _FROM_ZERO and v <= 0:
                    raise ScenarioError(f"scenario parameter {key!r} must be > 0, got {quote(getattr(self, key))}")
                if not low <= v <= high:
                    raise ScenarioError(f"scenario parameter {key!r} = {quote(getattr(self, key))} lies outside "
                                        f"[{low:g}, {high:g}]{unit}, its physical range")
        for key in ("num_devices", "max_steps"):
            object.__setattr__(self, key, int(getattr(self, key)))
        for key in ("area_x", "area_y"):
            if not _is_multiple(getattr(self, key), self.step_length):
                raise ScenarioError(f"scenario parameter {key!r} = {getattr(self, key)!r} is not a multiple of "
                                    f"step_length = {self.step_length!r}")
        nx, ny = self.lattice_shape
        if nx * ny > MAX_LATTICE_POINTS:
            raise ScenarioError(f"scenario parameter 'step_length' = {self.step_length!r} makes a lattice of {nx} x "
                                f"{ny} points over the area; at most {MAX_LATTICE_POINTS:,}")
        for key in ("start", "destination"):
            x, y = getattr(self, key)
            if not (0 <= x <= self.area_x and 0 <= y <= self.area_y):
                raise ScenarioError(f"scenario parameter {key!r} = {getattr(self, key)!r} lies outside the area "
                                    f"[0, {self.area_x}] x [0, {self.area_y}]")
            if not (_is_multiple(x, self.step_length) and _is_multiple(y, self.step_length)):
                raise ScenarioError(f"scenario parameter {key!r} = {getattr(self, key)!r} is off the "
                                    f"{self.step_length} m lattice")
        if self.start == self.destination:
            raise ScenarioError(f"scenario parameters 'start' and 'destination' coincide: {self.start!r}")
        if self.shortest_path_cost > self.battery_capacity:
            raise ScenarioError(f"scenario parameter 'battery_capacity' = {self.battery_capacity!r} cannot reach "
                                f"the destination (shortest path costs {self.shortest_path_cost})")

    # --- derived quantities -------------------------------------------------------------------------------
    @property
    def lattice_shape(self) -> tuple[int, int]:
        """Number of lattice points along x and y (both borders included)."""
        return round(self.area_x / self.step_length) + 1, round(self.area_y / self.step_length) + 1

    @property
    def start_index(self) -> tuple[int, int]:
        return self.lattice_index(self.start)

    @property
    def destination_index(self) -> tuple[int, int]:
        return self.lattice_index(self.destination)

    def lattice_index(self, xy: tuple[float, float]) -> tuple[int, int]:
        return round(xy[0] / self.step_length), round(xy[1] / self.step_length)

    @property
    def length_scale(self) -> float:
        """L = max(area_x, area_y): the observation's offsets and distances are in units of L (DESIGN §2)."""
        return max(self.area_x, self.area_y)

    @property
    def shortest_path_cost(self) -> float:
        """Battery of the shortest lattice route from start to destination (32 in the default scenario)."""
        (sx, sy), (fx, fy) = self.start_index, self.destination_index
        return (abs(sx - fx) + abs(sy - fy)) * self.move_cost

    @property
    def total_data(self) -> float:
        """Σ_k D0^k, the normaliser of the data objective."""
        return self.num_devices * self.initial_data

    @property
    def city_path(self) -> Path:
        path = Path(self.city_file)
        return path if path.is_absolute() else Path(self.base_dir) / path

    def parameters(self) -> dict[str, Any]:
        """The scenario as a parameter mapping (what a parameter file holds)."""
        values = dataclasses.asdict(self)
        values.pop("base_dir")
        return {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}

    def fingerprint(self) -> str:
        """Short hash of every parameter but the city file's name, and of the city's data (its height map, not the
        file's bytes or the path's spelling); checkpoints carry it. Two spellings of one city give one fingerprint,
        and so do two files of the same heights."""
        parameters = {k: v for k, v in self.parameters().items() if k != "city_file"}
        digest = hashlib.sha256(b"uav_morl.scenario/2 " + json.dumps(parameters, sort_keys=True).encode())
        digest.update(city_digest(self.city_path))
        return digest.hexdigest()[:16]

    def legacy_fingerprint(self, city_file: str | None = None) -> str:
        """The fingerprint checkpoints carried before :meth:`fingerprint` went by content (the shipped policy's
        among them): every parameter, ``city_file`` as spelled — ``city_file`` here: the checkpoint's spelling —
        and the city file's bytes. Kept so that those checkpoints still load."""
        parameters = {**self.parameters(), **({"city_file": city_file} if city_file is not None else {})}
        digest = hashlib.sha256(json.dumps(parameters, sort_keys=True).encode())
        if self.city_path.exists():
            digest.update(self.city_path.read_bytes())
        return digest.hexdigest()[:16]

    def fingerprints(self, city_file: str | None = None) -> tuple[str, str]:
        """The fingerprints a checkpoint of this scenario may carry: by content, and the legacy one (with the
        checkpoint's own spelling of ``city_file``, when given)."""
        return self.fingerprint(), self.legacy_fingerprint(city_file)

    def replace(self, **changes: Any) -> "Scenario":
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, values: dict[str, Any], base_dir: str | Path = PARAMS_DIR) -> "Scenario":
        known = {f.name for f in dataclasses.fields(cls)} - {"base_dir"}
        unknown = sorted(set(values) - known, key=str)
        if unknown:
            raise ScenarioError(f"unknown scenario parameter {quote(unknown[0])} (value {quote(values[unknown[0]])}); "
                                f"known: {', '.join(sorted(known))}")
        return cls(**values, base_dir=str(base_dir))

    @classmethod
    def load(cls, path: str | Path = DEFAULT_SCENARIO_FILE, node: str = SCENARIO_NODE) -> "Scenario":
        """Read the scenario from the ``node`` (or ``/**``) section of a ROS 2 parameter file."""
        path = Path(path)
        return cls.from_mapping(node_parameters(path, node), base_dir=path.resolve().parent)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_multiple(value: float, step: float) -> bool:
    ratio = value / step
    return abs(ratio - round(ratio)) < 1e-9


def city_digest(path: Path) -> bytes:
    """SHA-256 of a city file's height map (shape, dtype and values) and cell size; of nothing when there is no
    file yet (``uav-morl city`` writes it after reading the scenario)."""
    if not path.exists():
        return hashlib.sha256(b"no city").digest()
    with open(path, "rb") as fh:
        if fh.read(4) != b"PK\x03\x04":
            raise ScenarioError(f"scenario parameter 'city_file' names {path}, which is not a city file (an .npz "
                                f"written by `uav-morl city`): it is not an .npz archive")
    try:
        with np.load(path, allow_pickle=False) as data:
            heights = np.ascontiguousarray(data["heights"])
            cell = float(data["cell"])
    except Exception as err:                     # not an .npz, no heights, pickled data ...
        raise ScenarioError(f"scenario parameter 'city_file' names {path}, which is not a city file (an .npz "
                            f"written by `uav-morl city`): {type(err).__name__}: {quote(str(err))}") from None
    digest = hashlib.sha256(f"{heights.shape} {heights.dtype.str} {cell!r} ".encode())
    digest.update(heights.tobytes())
    return digest.digest()
