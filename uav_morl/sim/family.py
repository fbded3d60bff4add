"""A family of scenarios: ranges and lists over one base scenario, from which training draws a scenario a mission.

A family file is a ROS 2 parameter file (section ``scenario_family`` or ``/**``)::

    /**:
      ros__parameters:
        scenario_file: scenario.yaml            # every parameter not listed here is the base scenario's
        num_devices: [1, 16]                    # K: integers low..high, both included (1..16 at most)
        battery_capacity: [70.0, 150.0]         # b0: uniform in [low, high]
        initial_data: [3000.0, 3000.0]          # D0 per device: uniform in [low, high]
        starts: [120.0, 200.0, 40.0, 760.0]     # p_I choices, x, y pairs (ROS 2 arrays are flat)
        destinations: [520.0, 440.0]            # p_F choices, x, y pairs
        city_files: [city.npz]                  # city choices: files (relative to this file's folder) ...
        city_seeds: [7, 11]                     # ... and cities drawn by `uav-morl city --seed S`
        base_share: 0.25                        # the share of missions flown in the base scenario itself

A range is ``[low, high]`` with ``low <= high`` (equal: a constant); a list of choices is drawn uniformly; a
start and a destination are drawn until they differ. A key not given is the base scenario's value alone.
``base_share`` (0 unless given) weights the draw towards the base scenario: that share of the missions is the base
scenario as its file gives it (its K, b0, D0, p_I, p_F and city, which must then be members), the others are drawn
as above. It changes what training sees, not the family's members, so a checkpoint's family does not carry it.

Everything is checked at load, before anything is written: empty or inverted ranges, K outside 1..16, choices
off the lattice or outside the area, a start or destination in a building of some city, a city file that does not
parse, and a battery range whose low end cannot fly some start to some destination. Each error names the key and
the value. :meth:`Family.outside` says why a scenario is not a member (the parameter, its value and the range),
which is what a checkpoint's family answers to a scenario it was not trained for.
"""

import math
import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from msg_adapters.quoting import quote
from uav_morl.ros_params import node_parameters
from uav_morl.scenario import DEFAULT_SCENARIO_FILE, Scenario, ScenarioError, _is_number, city_digest
from uav_morl.sim.city import CELL, City, CityFileError
from uav_morl.sim.line_of_sight import _cache_dir
from uav_morl.sim.world import World, world_for

FAMILY_NODE = "scenario_family"
MAX_DEVICES = 16
MAX_CHOICES = 64
RANGE_KEYS = ("num_devices", "battery_capacity", "initial_data")
KEYS = ("scenario_file", *RANGE_KEYS, "starts", "destinations", "city_files", "city_seeds", "base_share")


class Mission(NamedTuple):
    """A scenario drawn from a family, as the batched simulator takes it: K, b0, D0, p_I and p_F as lattice indices,
    and the city's index in the family's list."""

    num_devices: int
    battery_capacity: float
    initial_data: float
    start: tuple[int, int]
    destination: tuple[int, int]
    city: int


class FamilyError(ScenarioError):
    """A family file with an invalid value; the message names the key and the value."""


@dataclass(frozen=True)
class Family:
    """The scenarios of a family: ``base`` with K, b0 and D0 in their ranges, a start, a destination and a city
    among the choices."""

    base: Scenario
    num_devices: tuple[int, int]
    battery_capacity: tuple[float, float]
    initial_data: tuple[float, float]
    starts: tuple[tuple[float, float], ...]
    destinations: tuple[tuple[float, float], ...]
    city_files: tuple[str, ...]
    """Absolute paths of the cities (those given by seed are generated once into the cache)."""
    cities: tuple[str, ...] = ()
    """Their digests (:func:`city_key`): what membership and a checkpoint go by, not the paths' spelling."""
    base_share: float = 0.0
    """The share of missions :meth:`draw` makes the base scenario itself (a weighting, not a membership)."""

    def __post_init__(self) -> None:
        if not self.cities:
            object.__setattr__(self, "cities", tuple(city_key(Path(path)) for path in self.city_files))

    # --- membership -------------------------------------------------------------------------------------
    def outside(self, scenario: Scenario) -> str | None:
        """Why ``scenario`` is not a member (the parameter, its value and what the family allows), or None. The
        cities are what training draws from, not a bound: any city of the family's area is a member (another
        city is the test of a generalist), as the fixed parameters (area, altitude, lattice) are checked."""
        for key in RANGE_KEYS:
            low, high = getattr(self, key)
            value = getattr(scenario, key)
            if not low <= value <= high:
                return f"scenario parameter {key!r} = {value:g} lies outside the family's range [{low:g}, {high:g}]"
        for key, choices in (("start", self.starts), ("destination", self.destinations)):
            if tuple(getattr(scenario, key)) not in choices:
                return (f"scenario parameter {key!r} = {list(getattr(scenario, key))} is none of the family's "
                        f"{_points(choices)}")
        fixed = set(self.base.parameters()) - set(RANGE_KEYS) - {"start", "destination", "city_file"}
        for key in sorted(fixed):
            if getattr(scenario, key) != getattr(self.base, key):
                return (f"scenario parameter {key!r} = {quote(getattr(scenario, key))} differs from the family's "
                        f"{quote(getattr(self.base, key))}")
        return None

    # --- drawing ----------------------------------------------------------------------------------------
    def draw(self, rng: np.random.Generator) -> "Mission":
        """One mission's scenario, as numbers: the base scenario with probability ``base_share``, else uniform over
        each range and list (no draw is spent on the share when it is 0)."""
        if self.base_share > 0 and rng.random() < self.base_share:
            return self.base_mission
        k = int(rng.integers(self.num_devices[0], self.num_devices[1] + 1))
        battery = float(rng.uniform(*self.battery_capacity))
        data = float(rng.uniform(*self.initial_data))
        while True:
            start = self.starts[int(rng.integers(len(self.starts)))]
            destination = self.destinations[int(rng.integers(len(self.destinations)))]
            if start != destination:
                break
        return Mission(k, battery, data, self.base.lattice_index(start), self.base.lattice_index(destination),
                       int(rng.integers(len(self.city_files))))

    @cached_property
    def base_mission(self) -> "Mission | None":
        """The base scenario as a mission, its city found among the family's by content (read once, not at every
        draw); None when its city is none of them."""
        base = self.base
        key = city_key(base.city_path.resolve())
        if key not in self.cities:
            return None
        return Mission(base.num_devices, base.battery_capacity, base.initial_data, base.lattice_index(base.start),
                       base.lattice_index(base.destination), self.cities.index(key))

    def scenario(self, mission: "Mission") -> Scenario:
        """The scenario of a mission drawn by :meth:`draw`."""
        step = self.base.step_length
        return self.base.replace(num_devices=mission.num_devices, battery_capacity=mission.battery_capacity,
                                 initial_data=mission.initial_data,
                                 start=(mission.start[0] * step, mission.start[1] * step),
                                 destination=(mission.destination[0] * step, mission.destination[1] * step),
                                 city_file=self.city_files[mission.city])

    def city_worlds(self) -> list[World]:
        """The world of each city, in the family's order (process-wide: :func:`uav_morl.sim.world.world_for`)."""
        return [world_for(self.base.replace(city_file=path)) for path in self.city_files]

    def world(self, mission: "Mission") -> World:
        """The world of a mission: its city's tables under its scenario (:meth:`uav_morl.sim.world.World.under`)."""
        city = world_for(self.base.replace(city_file=self.city_files[mission.city]))
        return city.under(self.scenario(mission))

    def sample(self, rng: np.random.Generator) -> Scenario:
        """One scenario of the family (:meth:`draw`, as a :class:`~uav_morl.scenario.Scenario`)."""
        return self.scenario(self.draw(rng))

    def as_dict(self) -> dict[str, Any]:
        """What a checkpoint carries: the ranges, the choices and the cities' digests (not their paths)."""
        return {"num_devices": list(self.num_devices), "battery_capacity": list(self.battery_capacity),
                "initial_data": list(self.initial_data), "starts": [list(p) for p in self.starts],
                "destinations": [list(p) for p in self.destinations],
                "cities": sorted(self.cities)}

    @classmethod
    def described(cls, described: dict[str, Any], base: Scenario) -> "Family":
        """The family of :meth:`as_dict` (a checkpoint's) over ``base``: enough to answer :meth:`outside`."""
        return cls(base, tuple(described["num_devices"]), tuple(described["battery_capacity"]),
                   tuple(described["initial_data"]), tuple(tuple(p) for p in described["starts"]),
                   tuple(tuple(p) for p in described["destinations"]), (), tuple(described["cities"]))

    # --- loading ----------------------------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path) -> "Family":
        path = Path(path)
        return cls.from_mapping(node_parameters(path, FAMILY_NODE), base_dir=path.resolve().parent)

    @classmethod
    def from_mapping(cls, values: dict[str, Any], base_dir: str | Path) -> "Family":
        base_dir = Path(base_dir)
        unknown = sorted(set(values) - set(KEYS), key=str)
        if unknown:
            raise FamilyError(f"unknown family parameter {quote(unknown[0])} (value {quote(values[unknown[0]])}); "
                              f"known: {', '.join(KEYS)}")
        scenario_file = values.get("scenario_file", str(DEFAULT_SCENARIO_FILE))
        if not isinstance(scenario_file, str) or not scenario_file:
            raise FamilyError(f"family parameter 'scenario_file' must be a path, got {quote(scenario_file)}")
        base = Scenario.load(_resolve(scenario_file, base_dir))
        ranges = {key: _range(key, values.get(key, [getattr(base, key)] * 2)) for key in RANGE_KEYS}
        k_low, k_high = ranges["num_devices"]
        if k_low != int(k_low) or k_high != int(k_high) or not 1 <= k_low <= k_high <= MAX_DEVICES:
            raise FamilyError(f"family parameter 'num_devices' = {quote(values.get('num_devices'))} must be "
                              f"integers within 1..{MAX_DEVICES}")
        ranges["num_devices"] = (int(k_low), int(k_high))
        starts = _points_of("starts", values.get("starts", list(base.start)))
        destinations = _points_of("destinations", values.get("destinations", list(base.destination)))
        cities = _cities(values, base, base_dir)
        share = values.get("base_share", 0.0)
        if not _is_number(share) or not 0.0 <= float(share) <= 1.0:
            raise FamilyError(f"family parameter 'base_share' = {quote(share)} must be a number within [0, 1]")
        family = cls(base, ranges["num_devices"], ranges["battery_capacity"], ranges["initial_data"], starts,
                     destinations, tuple(cities), base_share=float(share))
        family._check(cities)
        if family.base_share > 0:
            why = family.outside(base)
            if why is None and family.base_mission is None:
                why = f"its city {quote(base.city_file)} is none of the family's cities"
            if why is not None:
                raise FamilyError(f"family parameter 'base_share' = {family.base_share:g} draws the base scenario "
                                  f"{quote(scenario_file)}, which is not a member: {why}")
        return family

    def _check(self, cities: dict[str, City]) -> None:
        if not any(s != d for s in self.starts for d in self.destinations):
            raise FamilyError(f"family parameters 'starts' = {_points(self.starts)} and 'destinations' = "
                              f"{_points(self.destinations)} leave no start apart from its destination")
        for city_file, city in cities.items():
            if city.extent != (self.base.area_x, self.base.area_y):
                raise FamilyError(f"family city {quote(city_file)} covers {city.extent} m, not the scenario's "
                                  f"area ({self.base.area_x:g}, {self.base.area_y:g}) m")
            if city.heights.max() >= self.base.altitude:
                raise FamilyError(f"family city {quote(city_file)} has a building of {city.heights.max():g} m, not "
                                  f"below the altitude {self.base.altitude:g} m")
            for key, points in (("starts", self.starts), ("destinations", self.destinations)):
                for x, y in points:
                    if (x, y) in (self.base.start, self.base.destination):
                        continue            # the base scenario's own (the paper's p_F stands on a 20 m roof)
                    height = _height_at(city, x, y)
                    if height > 0:
                        raise FamilyError(f"family parameter {key!r}: point ({x:g}, {y:g}) lies in a building "
                                          f"({height:g} m) of city {quote(city_file)}")
        for s in self.starts:
            for d in self.destinations:
                if s == d:
                    continue
                try:        # the scenario's own checks (lattice, area, a battery that reaches p_F), at the corners
                    self.base.replace(num_devices=self.num_devices[1], battery_capacity=self.battery_capacity[0],
                                      initial_data=self.initial_data[0], start=s, destination=d)
                except ScenarioError as err:
                    key = ("battery_capacity" if "'battery_capacity'" in str(err) else
                           "starts" if "'start'" in str(err) else "destinations")
                    raise FamilyError(f"family parameter {key!r}: {err}") from None


def _resolve(path: str, base_dir: Path) -> Path:
    p = Path(path)
    return p if p.is_absolute() else base_dir / p


def _range(key: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2 or not all(_is_number(v) for v in value):
        raise FamilyError(f"family parameter {key!r} must be a range [low, high] of two numbers, got {quote(value)}")
    low, high = float(value[0]), float(value[1])
    if not (math.isfinite(low) and math.isfinite(high)):
        raise FamilyError(f"family parameter {key!r} = {quote(value)} must be finite")
    if low > high:
        raise FamilyError(f"family parameter {key!r} = {quote(value)} is inverted: low {low:g} > high {high:g}")
    if low <= 0:
        raise FamilyError(f"family parameter {key!r} = {quote(value)} must be > 0")
    return low, high


def _points_of(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, (list, tuple)) or not value or len(value) % 2 or not all(_is_number(v) for v in value):
        raise FamilyError(f"family parameter {key!r} must be x, y pairs in one flat list of numbers, got "
                          f"{quote(value)}")
    if len(value) > 2 * MAX_CHOICES:
        raise FamilyError(f"family parameter {key!r} lists {len(value) // 2} points; at most {MAX_CHOICES}")
    return tuple(dict.fromkeys((float(value[i]), float(value[i + 1])) for i in range(0, len(value), 2)))


def _cities(values: dict[str, Any], base: Scenario, base_dir: Path) -> dict[str, City]:
    """The family's cities by absolute path, each loaded once (a file that is not a city is refused here)."""
    files = values.get("city_files", [] if "city_seeds" in values else [str(base.city_path)])
    seeds = values.get("city_seeds", [])
    if not isinstance(files, (list, tuple)) or not all(isinstance(f, str) and f for f in files):
        raise FamilyError(f"family parameter 'city_files' must be a list of paths, got {quote(files)}")
    if not isinstance(seeds, (list, tuple)) or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                                       for s in seeds):
        raise FamilyError(f"family parameter 'city_seeds' must be a list of non-negative integers, got "
                          f"{quote(seeds)}")
    if not files and not seeds:
        raise FamilyError("family parameters 'city_files' and 'city_seeds' are both empty: no city to fly in")
    if len(files) + len(seeds) > MAX_CHOICES:
        raise FamilyError(f"the family lists {len(files) + len(seeds)} cities; at most {MAX_CHOICES}")
    paths = []
    for f in files:
        path = _resolve(f, base_dir)
        if not path.exists():
            raise FamilyError(f"family parameter 'city_files': {quote(f)} not found (at {path})")
        paths.append(path.resolve())
    paths += [city_of_seed(int(seed), (base.area_x, base.area_y)) for seed in seeds]
    cities = {}
    for path in dict.fromkeys(paths):
        try:
            cities[str(path)] = City.load(path)
        except CityFileError as err:
            raise FamilyError(f"family parameter 'city_files': {err}") from None
    return cities


def city_key(path: Path) -> str:
    """A city's identity: the digest of its height map (two files of the same heights are one city)."""
    return city_digest(path).hex()[:16]


def city_of_seed(seed: int, area: tuple[float, float]) -> Path:
    """The city of ``seed`` over ``area``, generated once into the cache (what ``uav-morl city --seed`` writes)."""
    path = _cache_dir() / f"city-seed{seed}-{area[0]:g}x{area[1]:g}.npz"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.partial.npz")           # a parallel writer's is its own
        City.generate(seed, area).save(partial)
        partial.replace(path)
    return path


def _height_at(city: City, x: float, y: float) -> float:
    """The tallest of the city cells that touch the point (x, y): a point on a building's wall is in it."""
    i0, j0 = int(np.floor(x / CELL)), int(np.floor(y / CELL))
    cells = [(i, j) for i in (i0 - 1, i0) for j in (j0 - 1, j0) if 0 <= i < city.shape[0] and 0 <= j < city.shape[1]
             and i * CELL <= x <= (i + 1) * CELL and j * CELL <= y <= (j + 1) * CELL]
    return max((float(city.heights[i, j]) for i, j in cells), default=0.0)


def _points(points) -> str:
    return "[" + ", ".join(f"({x:g}, {y:g})" for x, y in points) + "]"
