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

from uav_morl.ros_params import node_parameters

#: Node name whose section (or the ``/**`` wildcard) holds the scenario in a parameter file.
SCENARIO_NODE = "harvest_sim"
PARAMS_DIR = Path(__file__).resolve().parent.parent / "params"
DEFAULT_SCENARIO_FILE = PARAMS_DIR / "scenario.yaml"


class ScenarioError(ValueError):
    """A scenario parameter with an invalid value; the message names the key and the value."""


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
        for key in ("start", "destination", "path_loss_exponent", "gain_at_1m_db", "shadowing_variance_db2"):
            value = getattr(self, key)
            if not isinstance(value, (list, tuple)) or len(value) != 2:
                raise ScenarioError(f"scenario parameter {key!r} must be a pair of numbers, got {value!r}")
            object.__setattr__(self, key, (float(value[0]), float(value[1])))
        for key, value in dataclasses.asdict(self).items():
            if key in ("city_file", "base_dir"):
                continue
            numbers = value if isinstance(value, tuple) else (value,)
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in numbers):
                raise ScenarioError(f"scenario parameter {key!r} must be finite numbers, got {value!r}")
        self._validate()

    def _validate(self) -> None:
        positive = ("area_x", "area_y", "altitude", "step_length", "battery_capacity", "move_cost", "hover_cost",
                    "initial_data", "bandwidth_factor", "slot")
        for key in positive:
            if getattr(self, key) <= 0:
                raise ScenarioError(f"scenario parameter {key!r} must be > 0, got {getattr(self, key)!r}")
        for key in ("num_devices", "max_steps"):
            value = getattr(self, key)
            if int(value) != value or value <= 0:
                raise ScenarioError(f"scenario parameter {key!r} must be a positive integer, got {value!r}")
            object.__setattr__(self, key, int(value))
        for key in ("area_x", "area_y"):
            if not _is_multiple(getattr(self, key), self.step_length):
                raise ScenarioError(f"scenario parameter {key!r} = {getattr(self, key)!r} is not a multiple of "
                                    f"step_length = {self.step_length!r}")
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
        if min(self.shadowing_variance_db2) < 0:
            raise ScenarioError(f"scenario parameter 'shadowing_variance_db2' must be >= 0, got "
                                f"{self.shadowing_variance_db2!r}")
        if min(self.path_loss_exponent) <= 0:
            raise ScenarioError(f"scenario parameter 'path_loss_exponent' must be > 0, got "
                                f"{self.path_loss_exponent!r}")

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
        """Short hash of every parameter and of the city's bytes; checkpoints carry it."""
        payload = json.dumps(self.parameters(), sort_keys=True).encode()
        digest = hashlib.sha256(payload)
        if self.city_path.exists():
            digest.update(self.city_path.read_bytes())
        return digest.hexdigest()[:16]

    def replace(self, **changes: Any) -> "Scenario":
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, values: dict[str, Any], base_dir: str | Path = PARAMS_DIR) -> "Scenario":
        known = {f.name for f in dataclasses.fields(cls)} - {"base_dir"}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ScenarioError(f"unknown scenario parameter {unknown[0]!r} (value {values[unknown[0]]!r}); "
                                f"known: {', '.join(sorted(known))}")
        return cls(**values, base_dir=str(base_dir))

    @classmethod
    def load(cls, path: str | Path = DEFAULT_SCENARIO_FILE, node: str = SCENARIO_NODE) -> "Scenario":
        """Read the scenario from the ``node`` (or ``/**``) section of a ROS 2 parameter file."""
        path = Path(path)
        return cls.from_mapping(node_parameters(path, node), base_dir=path.resolve().parent)


def _is_multiple(value: float, step: float) -> bool:
    ratio = value / step
    return abs(ratio - round(ratio)) < 1e-9
