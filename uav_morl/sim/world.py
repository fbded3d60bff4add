"""The static world of a scenario: the city, its free cells and the LoS table, loaded once per process.

Everything here is fixed for a scenario and shared read-only by every environment built from it. A reset draws
a placement and the episode's shadowing table from its generator; nothing else is random.
"""

import dataclasses
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from uav_morl.scenario import Scenario
from uav_morl.sim.city import City
from uav_morl.sim.devices import draw_placement
from uav_morl.sim.line_of_sight import los_table
from uav_morl.sim.transition import Physics


@dataclass(frozen=True)
class World:
    scenario: Scenario
    city: City
    free_cells: np.ndarray   # (F, 2) cell indices
    free_xy: np.ndarray      # (F, 2) ground coordinates of their centres
    free_index: np.ndarray   # (nx, ny) free-cell index, −1 on buildings
    los: np.ndarray          # (F, lattice points) bool
    physics: Physics

    @classmethod
    def build(cls, scenario: Scenario, city: City | None = None) -> "World":
        city = city if city is not None else City.load(scenario.city_path)
        if city.extent != (scenario.area_x, scenario.area_y):
            raise ValueError(f"city extent {city.extent} m differs from the scenario area "
                             f"({scenario.area_x}, {scenario.area_y}) m")
        free = city.free_cells()
        index = np.full(city.shape, -1, dtype=np.int64)
        index[free[:, 0], free[:, 1]] = np.arange(len(free))
        table = los_table(city, scenario.altitude, scenario.lattice_shape, scenario.step_length)
        return cls(scenario, city, free, City.cell_centres(free), index, table, Physics.from_scenario(scenario))

    def under(self, scenario: Scenario) -> "World":
        """This city's tables under another scenario's constants (K, battery, start, destination, data): the same
        city, altitude and lattice, so no table is built again."""
        mine, theirs = self.scenario, scenario
        same = (mine.area_x, mine.area_y, mine.altitude, mine.step_length) == \
            (theirs.area_x, theirs.area_y, theirs.altitude, theirs.step_length)
        if not same or Path(mine.city_path).resolve() != Path(theirs.city_path).resolve():
            return world_for(scenario)
        return dataclasses.replace(self, scenario=scenario, physics=Physics.from_scenario(scenario))

    def draw_episode(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A placement (free-cell indices) and the episode's shadowing draws (max_steps + 1, K)."""
        s = self.scenario
        cells = draw_placement(rng, len(self.free_cells), s.num_devices)
        return cells, rng.standard_normal((s.max_steps + 1, s.num_devices))


@lru_cache(maxsize=64)
def world_for(scenario: Scenario) -> World:
    """The process-wide world of a scenario (built on first use; as many as a family has cities stay built, so the
    batch and the demonstrator share them)."""
    return World.build(scenario)

