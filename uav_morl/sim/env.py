"""``uav_morl/Harvest-v0``: the paper's UAV data-harvesting MOMDP as a Gymnasium environment."""

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from uav_morl.scenario import Scenario
from uav_morl.sim.devices import placement_from_positions
from uav_morl.sim.observation import observation_bounds, observation_size
from uav_morl.sim.transition import BatchState, Rows, advance, begin
from uav_morl.sim.uav import NUM_ACTIONS
from uav_morl.sim.city import CELL
from uav_morl.sim.world import World, world_for


def resolve_scenario(scenario: Scenario | str | Path | None) -> Scenario:
    if scenario is None:
        return Scenario.load()
    if isinstance(scenario, Scenario):
        return scenario
    return Scenario.load(scenario)


class HarvestEnv(gym.Env):
    """A UAV crosses a city from p_I to p_F and harvests data from K ground IoT devices.

    **Description.** The city (600 m × 800 m, buildings up to 50 m) is fixed per scenario; K devices stand on
    random free cells, drawn anew at each reset, each holding D0 data units. The UAV flies at h = 60 m on a
    20 m lattice. In every slot the device with the best SNR above Σ = 15 dB (and data left) uploads at the
    Shannon rate of a LoS/NLoS channel with log-normal shadowing; then the UAV hovers or moves one step. Two
    objectives conflict: collect data, spend little battery. See DESIGN.md §2 and the paper, Sec. II–III-B.

    **Observation Space.** ``Box(low, high, (4 + 6K,), float32)`` (bounds from the area and the lattice): ``(b_SC, b, d_x, d_y)`` then, per device,
    ``(d_x^k, d_y^k, d^k, D^k, SNR^k, ρ^k)``, normalised as :mod:`uav_morl.sim.observation` documents.

    **Action Space.** ``Discrete(5)``: 0 hover, 1 north (+y), 2 west (−x), 3 south (−y), 4 east (+x) (eq. 1).
    ``info["action_mask"]`` (uint8, 5) marks the valid actions of the returned observation: inside the area
    and a battery margin ``b − b_SC ≥ 0`` after the step (the safety controller). A masked action is refused:
    the UAV hovers (or, if hovering is infeasible too, moves towards p_F) and ``info["refused"]`` is True.

    **Reward Space.** ``Box((0, −move_cost/b0), (1, 0), (2,), float32)``: ``[collected_n / Σ_k D0^k, −e_n / b0]``
    (eq. 16 normalised), so each objective's episode return lies in [0, 1] (in absolute value). Raw units are
    in ``info``: ``collected`` (data units) and ``energy`` (battery units) of the step; at the episode's end
    ``info["episode"]`` holds the totals (``data``, ``battery_used``, ``return``, ``length``).

    **Starting State.** p_0 = p_I with a full battery b0 and full buffers; ``reset(seed=s)`` fixes the placement
    and the shadowing of the whole episode. ``options={"devices": [(x, y), ...]}`` places devices explicitly.

    **Episode Termination.** Terminated on arrival at p_F. Truncated after ``max_steps`` = 200 slots (b0 divided
    by the hover cost; with valid actions only, the UAV always arrives first).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, scenario: Scenario | str | Path | None = None, render_mode: str | None = None,
                 world: World | None = None):
        self.scenario = resolve_scenario(scenario) if world is None else world.scenario
        self.world = world if world is not None else world_for(self.scenario)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        s = self.scenario
        k = s.num_devices
        self.observation_space = spaces.Box(*observation_bounds(s), (observation_size(k),), np.float32)
        self.action_space = spaces.Discrete(NUM_ACTIONS)
        self.reward_space = spaces.Box(np.array([0.0, -s.move_cost / s.battery_capacity], np.float32),
                                       np.array([1.0, 0.0], np.float32), (2,), np.float32)
        self.reward_dim = 2
        self._state = BatchState.empty(1, k, s.max_steps)
        self._obs = np.zeros((1, observation_size(k)), np.float32)
        self._mask = np.zeros((1, NUM_ACTIONS), np.uint8)
        self._reward = np.zeros((1, 2), np.float64)
        self._flags = np.zeros((3, 1), np.bool_)          # terminated, truncated, refused
        self._amounts = np.zeros((2, 1), np.float64)      # collected, energy
        self._action = np.zeros(1, np.int64)              # the action asked for
        self._ints = np.zeros((2, 1), np.int64)           # granted device, action applied (after refusal)
        self._all = np.zeros(1, np.int64)
        self._tables = self.world.los[None]                # the compiled core's stacked LoS tables: this one
        self._rows = Rows.alike(1, self.world.physics, k)
        self._path: list[tuple[int, int]] = []
        self._totals = np.zeros(3)                        # data, battery used, steps
        self._needs_reset = True

    # --- Gymnasium API -------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        cells, shadowing = self.world.draw_episode(self.np_random)
        if options and options.get("devices") is not None:
            cells = placement_from_positions(options["devices"], self.world.free_index, CELL)
            if len(cells) != self.scenario.num_devices:
                raise ValueError(f"options['devices'] holds {len(cells)} devices, the scenario has "
                                 f"num_devices = {self.scenario.num_devices}")
        st = self._state
        st.position[0] = self.scenario.start_index
        st.battery[0] = self.scenario.battery_capacity
        st.remaining[0] = self.scenario.initial_data
        st.step[0] = 0
        st.device_cell[0] = cells
        st.device_xy[0] = self.world.free_xy[cells]
        st.shadowing[0] = shadowing
        begin(self._all, *st.arrays(), self._tables, self.world.physics, *self._rows, self._obs, self._mask)
        self._path = [tuple(st.position[0])]
        self._totals[:] = 0.0
        self._needs_reset = False
        return self._obs[0].copy(), {"action_mask": self._mask[0].copy()}

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("step() called before reset() or after the episode ended")
        self._action[0] = int(action)
        advance(self._action, *self._state.arrays(), self._tables, self.world.physics, *self._rows, self._obs,
                self._mask, self._reward, self._flags[0], self._flags[1], self._amounts[0], self._amounts[1],
                self._ints[0], self._ints[1], self._flags[2])
        terminated, truncated = bool(self._flags[0, 0]), bool(self._flags[1, 0])
        collected, energy = float(self._amounts[0, 0]), float(self._amounts[1, 0])
        self._totals += (collected, energy, 1.0)
        self._path.append((int(self._state.position[0, 0]), int(self._state.position[0, 1])))
        info = {"action_mask": self._mask[0].copy(), "collected": collected, "energy": energy,
                "granted": int(self._ints[0, 0]), "refused": bool(self._flags[2, 0])}
        if terminated or truncated:
            self._needs_reset = True
            info["episode"] = self.episode_totals()
        return self._obs[0].copy(), self._reward[0].astype(np.float32), terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from uav_morl.sim.render import mission_image
        return mission_image(self.world, self.device_positions(), [self.path_xy()], self._state.remaining[0])

    # --- inspection ----------------------------------------------------------------------------------------
    def action_mask(self) -> np.ndarray:
        return self._mask[0].copy()

    def device_positions(self) -> np.ndarray:
        return self._state.device_xy[0].copy()

    def remaining_data(self) -> np.ndarray:
        return self._state.remaining[0].copy()

    def snr_db(self) -> np.ndarray:
        return self._state.snr_db[0].copy()

    @property
    def uav_xy(self) -> tuple[float, float]:
        i, j = self._state.position[0]
        return float(i * self.scenario.step_length), float(j * self.scenario.step_length)

    @property
    def battery(self) -> float:
        return float(self._state.battery[0])

    def path_xy(self) -> np.ndarray:
        return np.asarray(self._path, dtype=np.float64) * self.scenario.step_length

    def episode_totals(self) -> dict[str, Any]:
        data, used, steps = self._totals
        s = self.scenario
        return {"data": float(data), "battery_used": float(used), "length": int(steps),
                "return": np.array([data / s.total_data, -used / s.battery_capacity])}
