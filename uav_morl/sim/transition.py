"""One slot of the MDP for N scenarios at once: the compiled core that every face of the simulator shares.

At step n the UAV collects at p_n during the slot (the granted device's delivery), then applies a_n (eq. 2–3);
the vector reward is ``[collected_n / Σ_k D0^k, −e_n / b0]`` (eq. 16, normalised). The channel of the slot the
UAV arrives in is drawn on arrival (block fading: η is read from the episode's table of standard normals, one
draw per device per slot), so the observation shows the SNRs the next collection will use.

A masked action is refused: the UAV hovers, or, when hovering is itself infeasible (margin < hover cost), takes
the safety controller's move towards p_F. ``refused`` reports it.

:class:`uav_morl.sim.env.HarvestEnv` runs this with N = 1 and :class:`uav_morl.sim.batch.HarvestBatch` with
N > 1, which is why a batched scenario and a single environment with the same seed agree bit for bit.
"""

from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from uav_morl.sim.channel import ChannelParams, path_gain_db, rate, snr_db
from uav_morl.sim.observation import DEVICE_FEATURES, UAV_FEATURES, observe_into
from uav_morl.sim.scheduler import delivered, grant
from uav_morl.sim.uav import DX, DY, HOVER, NUM_ACTIONS, action_cost, action_mask_into, battery_to_destination, \
    toward_destination


UAV_SIZE, DEVICE_SIZE = len(UAV_FEATURES), len(DEVICE_FEATURES)


class Physics(NamedTuple):
    """The scenario's constants as the compiled core takes them."""

    step_length: float
    altitude: float
    lattice_x: int
    lattice_y: int
    destination_i: int
    destination_j: int
    battery_capacity: float
    move_cost: float
    hover_cost: float
    initial_data: float
    total_data: float
    slot: float
    threshold_db: float
    max_steps: int
    length_scale: float
    channel: ChannelParams

    @classmethod
    def from_scenario(cls, s) -> "Physics":
        (nx, ny), (fi, fj) = s.lattice_shape, s.destination_index
        return cls(float(s.step_length), float(s.altitude), nx, ny, fi, fj, float(s.battery_capacity),
                   float(s.move_cost), float(s.hover_cost), float(s.initial_data), float(s.total_data),
                   float(s.slot), float(s.snr_threshold_db), int(s.max_steps), float(s.length_scale),
                   ChannelParams.from_scenario(s))


class Rows(NamedTuple):
    """What may differ between the N missions of a batch drawn from a family (:mod:`uav_morl.sim.family`); one
    scenario's batch has every row alike (:meth:`alike`)."""

    destination: np.ndarray        # (N, 2) int64, lattice indices of p_F
    battery_capacity: np.ndarray   # (N,) float64, b0
    initial_data: np.ndarray       # (N,) float64, D0
    total_data: np.ndarray         # (N,) float64, K·D0, the normaliser of the data objective
    devices: np.ndarray            # (N,) int64, the mission's K: devices k >= K are absent (no data, a zero block)
    city: np.ndarray               # (N,) int64, the mission's city: its table in the stacked LoS tables

    @classmethod
    def alike(cls, n: int, ph: "Physics", num_devices: int) -> "Rows":
        """N rows of one scenario."""
        return cls(*_alike(n, num_devices, ph))


@dataclass
class BatchState:
    """Everything that changes during N episodes (arrays, leading axis = scenario)."""

    position: np.ndarray      # (N, 2) int64 lattice indices
    battery: np.ndarray       # (N,) float64
    remaining: np.ndarray     # (N, K) float64, data left per device
    step: np.ndarray          # (N,) int64, slot index n
    device_cell: np.ndarray   # (N, K) int64, index into the city's free cells
    device_xy: np.ndarray     # (N, K, 2) float64, ground coordinates
    shadowing: np.ndarray     # (N, max_steps + 1, K) float64, standard normals, one per device per slot
    snr_db: np.ndarray        # (N, K) float64, this slot's SNRs
    los: np.ndarray           # (N, K) bool, this slot's LoS flags

    @classmethod
    def empty(cls, n: int, k: int, max_steps: int) -> "BatchState":
        return cls(np.zeros((n, 2), np.int64), np.zeros(n), np.zeros((n, k)), np.zeros(n, np.int64),
                   np.zeros((n, k), np.int64), np.zeros((n, k, 2)), np.zeros((n, max_steps + 1, k)),
                   np.zeros((n, k)), np.zeros((n, k), np.bool_))

    def arrays(self) -> tuple:
        return (self.position, self.battery, self.remaining, self.step, self.device_cell, self.device_xy,
                self.shadowing, self.snr_db, self.los)


@numba.njit(cache=True)
def channel_into(e, position, step, device_cell, device_xy, shadowing, snr_out, los_out, los_table, ph, count=-1):
    """Draw the channel of env ``e``'s current slot: LoS from the table, gain, SNR; of its first ``count``
    devices (all by default; the others are absent: no signal, SNR −∞)."""
    i, j = position[e, 0], position[e, 1]
    x, y = i * ph.step_length, j * ph.step_length
    u = i * ph.lattice_y + j
    n = step[e]
    present = device_cell.shape[1] if count < 0 else count
    for k in range(present, device_cell.shape[1]):
        los_out[e, k] = False
        snr_out[e, k] = -np.inf
    for k in range(present):
        dx = x - device_xy[e, k, 0]
        dy = y - device_xy[e, k, 1]
        distance = np.sqrt(dx * dx + dy * dy + ph.altitude * ph.altitude)
        los = los_table[device_cell[e, k], u]
        los_out[e, k] = los
        snr_out[e, k] = snr_db(path_gain_db(distance, los, shadowing[e, n, k], ph.channel), ph.channel)


@numba.njit(cache=True)
def _observe(e, position, battery, remaining, device_xy, snr, obs_out, mask_out, ph, destination, battery_capacity,
             initial_data, devices):
    i, j = position[e, 0], position[e, 1]
    fi, fj = destination[e, 0], destination[e, 1]
    b_sc = battery_to_destination(i, j, fi, fj, ph.move_cost)
    observe_into(obs_out[e], i * ph.step_length, j * ph.step_length, battery[e], b_sc, remaining[e],
                 device_xy[e], snr[e], ph.altitude, fi * ph.step_length, fj * ph.step_length, battery_capacity[e],
                 initial_data[e], ph.length_scale, ph.threshold_db)
    obs_out[e, UAV_SIZE + DEVICE_SIZE * devices[e]:] = 0.0                    # absent devices: a zero block
    action_mask_into(mask_out[e], i, j, battery[e], fi, fj, ph.lattice_x, ph.lattice_y, ph.move_cost, ph.hover_cost)


@numba.njit(cache=True)
def begin(which, position, battery, remaining, step, device_cell, device_xy, shadowing, snr, los, los_tables, ph,
          destination, battery_capacity, initial_data, total_data, devices, city, obs_out, mask_out):
    """Draw the first slot's channel and write the observation and mask of the envs in ``which``: the scenario's
    constants in ``ph``, what may differ between rows in :class:`Rows` (unpacked), the cities' LoS tables stacked
    (one scenario: its table as ``table[None]``)."""
    for e in which:
        channel_into(e, position, step, device_cell, device_xy, shadowing, snr, los, los_tables[city[e]], ph,
                     devices[e])
        _observe(e, position, battery, remaining, device_xy, snr, obs_out, mask_out, ph, destination,
                 battery_capacity, initial_data, devices)


@numba.njit(cache=True)
def _alike(n, k, ph):
    destination = np.empty((n, 2), np.int64)
    destination[:, 0] = ph.destination_i
    destination[:, 1] = ph.destination_j
    return (destination, np.full(n, ph.battery_capacity), np.full(n, ph.initial_data), np.full(n, ph.total_data),
            np.full(n, k, np.int64), np.zeros(n, np.int64))


@numba.njit(cache=True)
def advance(actions, position, battery, remaining, step, device_cell, device_xy, shadowing, snr, los, los_tables, ph,
            destination, battery_capacity, initial_data, total_data, devices, city, obs_out, mask_out, reward_out,
            terminated_out, truncated_out, collected_out, energy_out, granted_out, applied_out, refused_out):
    """One slot for every env: collect, move, draw the next channel, observe (arguments as :func:`begin`'s).
    ``mask_out`` must hold the masks of the current observations on entry; it holds those of the next ones on
    exit."""
    for e in range(actions.shape[0]):
        i, j = position[e, 0], position[e, 1]
        fi, fj = destination[e, 0], destination[e, 1]
        a = actions[e]
        refused = a < 0 or a >= NUM_ACTIONS or mask_out[e, a] == 0
        if refused:
            a = HOVER if mask_out[e, HOVER] == 1 else toward_destination(i, j, fi, fj)
        # 1. collection during slot n at p_n (eq. 7-8)
        k = grant(snr[e], remaining[e], ph.threshold_db)
        collected = 0.0
        if k >= 0:
            collected = delivered(rate(snr[e, k], ph.channel), remaining[e, k], ph.slot)
            remaining[e, k] -= collected
        # 2. motion and battery (eq. 2-3)
        energy = action_cost(a, ph.move_cost, ph.hover_cost)
        position[e, 0] = i + DX[a]
        position[e, 1] = j + DY[a]
        battery[e] -= energy
        step[e] += 1
        # 3. reward (eq. 16, normalised) and episode end
        reward_out[e, 0] = collected / total_data[e]
        reward_out[e, 1] = -energy / battery_capacity[e]
        arrived = position[e, 0] == fi and position[e, 1] == fj
        terminated_out[e] = arrived
        truncated_out[e] = (not arrived) and step[e] >= ph.max_steps
        collected_out[e] = collected
        energy_out[e] = energy
        granted_out[e] = k
        applied_out[e] = a
        refused_out[e] = refused
        # 4. the next slot's channel and observation
        channel_into(e, position, step, device_cell, device_xy, shadowing, snr, los, los_tables[city[e]], ph,
                     devices[e])
        _observe(e, position, battery, remaining, device_xy, snr, obs_out, mask_out, ph, destination,
                 battery_capacity, initial_data, devices)
