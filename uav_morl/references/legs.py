"""Plans flown leg by leg: the plan follower and the simulator's slot, compiled for the planner's search.

The full-knowledge planner (:mod:`uav_morl.references.planner`) grows plans one device at a time. A *leg* is the
flight from a plan's state towards one device (or home to p_F) under the rule of
:class:`~uav_morl.references.plans.PlanFollower`, until the rule moves on — the device is emptied (there, or on
the way: then the route cuts the corner to the next one) or given up after ``patience`` slots without an upload
at its serving point — or the episode ends (arrival at p_F, which a route may cross on its way to a device, or
``max_steps``). The state where a leg ends is where the next leg starts, so a plan is its legs flown one after
the other, and plans that share a beginning share its flight.

:func:`fly_legs` flies many legs at once, slot by slot as :func:`uav_morl.sim.transition.advance` does: the
scheduler grants each slot to the best device in range (eq. 7–8), with the episode's own shadowing draws. Flown
leg after leg, a plan ends with the same data, battery and arrival, bit for bit, as
the batched simulator gives it (``test_planner.py`` checks every plan at K = 5).
"""

from typing import NamedTuple

import numba
import numpy as np

from uav_morl.sim.channel import path_gain_db, rate, snr_db
from uav_morl.sim.scheduler import delivered, grant
from uav_morl.sim.transition import Physics
from uav_morl.sim.uav import DX, DY, EAST, HOVER, NORTH, SOUTH, WEST, action_cost
from uav_morl.sim.world import World

#: How a leg ends: the rule moves on to the next device (a state to go on from), or the episode is over.
NEXT, ENDED = 0, 1
#: ``Episode.reach`` where a device can never be served.
UNREACHABLE = 1 << 30


class Episode(NamedTuple):
    """One placement's channel, per lattice point u = i·n_y + j and device, and what it allows."""

    gain_db: np.ndarray       # (lattice points, K) path gain without shadowing (eq. 4)
    los: np.ndarray           # (lattice points, K) bool
    shadowing: np.ndarray     # (max_steps + 1, K) the episode's standard normal draws
    points: np.ndarray        # (K, 2) the devices' serving points
    candidates: np.ndarray    # (lattice points, K) the devices that reach Σ at u in some slot, ascending; −1 after
    reach: np.ndarray         # (K, lattice points) fewest moves from u to p_F through a point where device k
    #                           reaches Σ in some slot (UNREACHABLE where none)

    @classmethod
    def for_placement(cls, world: World, device_cells: np.ndarray, shadowing: np.ndarray,
                      points: np.ndarray) -> "Episode":
        """The episode of a placement (its cells and draws, :meth:`~uav_morl.sim.world.World.draw_episode`), its
        devices served at ``points``."""
        device_cells = np.asarray(device_cells, np.int64)
        draws = np.ascontiguousarray(shadowing, np.float64)
        gain, los, candidates, reach = _tables(device_cells, world.free_xy[device_cells], world.los, draws,
                                               world.physics)
        return cls(gain, los, draws, np.asarray(points, np.int64), candidates, reach)


@numba.njit(cache=True)
def _tables(device_cell, device_xy, los_table, shadowing, ph):
    """Gain and LoS as :func:`uav_morl.sim.transition.channel_into` computes them; a device is a candidate at u
    when its SNR there with its largest shadowing draw of the episode reaches Σ (the SNR grows with the draw)."""
    k_count, points = device_cell.shape[0], ph.lattice_x * ph.lattice_y
    gain = np.empty((points, k_count))
    los = np.empty((points, k_count), np.bool_)
    candidates = np.full((points, k_count), -1, np.int64)
    served = np.zeros((k_count, points), np.bool_)
    largest = np.empty(k_count)
    for k in range(k_count):
        largest[k] = shadowing[:, k].max()
    for u in range(points):
        x, y = (u // ph.lattice_y) * ph.step_length, (u % ph.lattice_y) * ph.step_length
        c = 0
        for k in range(k_count):
            dx = x - device_xy[k, 0]
            dy = y - device_xy[k, 1]
            distance = np.sqrt(dx * dx + dy * dy + ph.altitude * ph.altitude)
            los[u, k] = los_table[device_cell[k], u]
            gain[u, k] = path_gain_db(distance, los[u, k], 0.0, ph.channel)
            sigma = ph.channel.sigma_los if los[u, k] else ph.channel.sigma_nlos
            if snr_db(gain[u, k] + sigma * largest[k], ph.channel) >= ph.threshold_db:
                candidates[u, c] = k
                c += 1
                served[k, u] = True
    reach = np.full((k_count, points), UNREACHABLE, np.int64)
    for k in range(k_count):
        for v in range(points):
            if not served[k, v]:
                continue
            vi, vj = v // ph.lattice_y, v % ph.lattice_y
            home = abs(vi - ph.destination_i) + abs(vj - ph.destination_j)
            for u in range(points):
                moves = abs(u // ph.lattice_y - vi) + abs(u % ph.lattice_y - vj) + home
                if moves < reach[k, u]:
                    reach[k, u] = moves
    return gain, los, candidates, reach


class Legs(NamedTuple):
    """Plan states, one per row, where the rule moves on to a next device.

    ``last_granted``: the device granted the slot before (−1: none), which is how the rule sees an upload.
    ``fresh``: the rule gave a device up in this slot, so it heads for the next one at once — without passing
    over emptied devices or counting the wait until the next slot — as :class:`PlanFollower` does.
    ``done``: bit k set once device k is emptied or given up; a plan need not list it again.
    """

    position: np.ndarray      # (N, 2) int64 lattice indices
    battery: np.ndarray       # (N,)
    step: np.ndarray          # (N,) int64
    remaining: np.ndarray     # (N, K)
    last_granted: np.ndarray  # (N,) int64
    fresh: np.ndarray         # (N,) bool
    done: np.ndarray          # (N,) int64 bit mask
    data: np.ndarray          # (N,) data collected so far

    @classmethod
    def start(cls, scenario) -> "Legs":
        """The state at p_I, before the first slot."""
        return cls(np.array([scenario.start_index], np.int64), np.array([float(scenario.battery_capacity)]),
                   np.zeros(1, np.int64), np.full((1, scenario.num_devices), float(scenario.initial_data)),
                   np.full(1, -1, np.int64), np.zeros(1, np.bool_), np.zeros(1, np.int64), np.zeros(1))

    def take(self, rows) -> "Legs":
        return Legs(*(a[rows] for a in self))

    @staticmethod
    def concatenate(parts: list["Legs"]) -> "Legs":
        return Legs(*(np.concatenate(arrays) for arrays in zip(*parts)))


def fly_legs(legs: Legs, rows: np.ndarray, targets: np.ndarray, episode: Episode, ph: Physics,
             patience: int = 2) -> tuple[Legs, np.ndarray, np.ndarray]:
    """Fly leg n from state ``rows[n]`` towards device ``targets[n]`` (−1: home to p_F).

    Returns the states where the legs end, how each ended (:data:`NEXT` or :data:`ENDED`) and, for the ended
    ones, whether the UAV arrived at p_F (else the episode ran out of slots).
    """
    rows, targets = np.asarray(rows, np.int64), np.asarray(targets, np.int64)
    out = legs.take(rows)
    outcome = np.zeros(len(rows), np.int64)
    arrived = np.zeros(len(rows), np.bool_)
    if len(rows):
        _fly(targets, *out, outcome, arrived, episode.gain_db, episode.los, episode.shadowing, episode.candidates,
             episode.points, ph, patience)
    return out, outcome, arrived


@numba.njit(cache=True)
def _toward(i, j, gi, gj):
    """:func:`uav_morl.references.plans.toward` for one UAV: x first, HOVER when there."""
    if gi > i:
        return EAST
    if gi < i:
        return WEST
    if gj > j:
        return NORTH
    if gj < j:
        return SOUTH
    return HOVER


@numba.njit(cache=True)
def _fly(targets, position, battery, step, remaining, last_granted, fresh, done, data, outcome, arrived,
         gain, los, shadowing, candidates, points, ph, patience):
    fi, fj = ph.destination_i, ph.destination_j
    k_count = remaining.shape[1]
    snr, left = np.empty(k_count), np.empty(k_count)
    for n in range(targets.shape[0]):
        t = targets[n]
        waited = 0
        first = True
        while True:
            i, j = position[n, 0], position[n, 1]
            # the rule (PlanFollower.act): move on, or head for the device's point (home when t = −1)
            if not (first and fresh[n]):
                if t >= 0 and remaining[n, t] <= 0.0:             # emptied, here or on the way
                    outcome[n] = NEXT
                    break
                if t >= 0 and i == points[t, 0] and j == points[t, 1]:
                    waited = 0 if last_granted[n] == t else waited + 1
                    if waited > patience:                         # out of range even here: give it up
                        done[n] |= 1 << t
                        fresh[n] = True
                        outcome[n] = NEXT
                        break
            first = False
            fresh[n] = False
            a = _toward(i, j, points[t, 0], points[t, 1]) if t >= 0 else _toward(i, j, fi, fj)
            cost = action_cost(a, ph.move_cost, ph.hover_cost)
            ti, tj = i + DX[a], j + DY[a]
            if battery[n] - cost - ph.move_cost * (abs(ti - fi) + abs(tj - fj)) < 0.0:
                a = _toward(i, j, fi, fj)                        # masked: the safety controller's move
                cost = action_cost(a, ph.move_cost, ph.hover_cost)
                ti, tj = i + DX[a], j + DY[a]
            # the simulator's slot (transition.advance): collect at p_n with this slot's channel, then move
            u = i * ph.lattice_y + j
            c = 0
            while c < k_count and candidates[u, c] >= 0:           # only they can reach Σ here
                d = candidates[u, c]
                sigma = ph.channel.sigma_los if los[u, d] else ph.channel.sigma_nlos
                snr[c] = snr_db(gain[u, d] + sigma * shadowing[step[n], d], ph.channel)
                left[c] = remaining[n, d]
                c += 1
            g = grant(snr[:c], left[:c], ph.threshold_db)         # ascending devices: ties go to the lowest
            if g >= 0:
                got = delivered(rate(snr[g], ph.channel), left[g], ph.slot)
                g = candidates[u, g]
                remaining[n, g] -= got
                data[n] += got
                if remaining[n, g] <= 0.0:
                    done[n] |= 1 << g
            last_granted[n] = g
            position[n, 0], position[n, 1] = ti, tj
            battery[n] -= cost
            step[n] += 1
            if ti == fi and tj == fj:
                outcome[n], arrived[n] = ENDED, True
                break
            if step[n] >= ph.max_steps:
                outcome[n] = ENDED
                break
