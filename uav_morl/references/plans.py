"""Plans: ordered subsets of the devices, where each device is served, and the batched rule that flies them.

A plan is an ordered subset of the devices. It is flown closed-loop on observations: to each device's *serving
point* in turn — the lattice point with the best mean SNR to it (:func:`serving_cells`) — hovering there while the
device uploads; a device already emptied on the way is passed over, one that uploads nothing for ``patience``
slots at its point (out of range even there) is given up; after the last device, to p_F. A move the mask forbids
becomes the safety controller's move towards p_F. The full-knowledge planner flies every plan of a placement at
once (:mod:`uav_morl.references.planner`); a guided mission flies the one tour planned for it
(:mod:`uav_morl.references.tour`). Both use :class:`PlanFollower`, one row per plan.
"""

import itertools
from functools import lru_cache

import numpy as np

from uav_morl.sim.observation import DEVICE_FEATURES, UAV_FEATURES
from uav_morl.sim.serving import serving_lattice
from uav_morl.sim.uav import EAST, HOVER, NORTH, SOUTH, WEST
from uav_morl.sim.world import World

_U, _D = len(UAV_FEATURES), len(DEVICE_FEATURES)


@lru_cache(maxsize=4)
def _enumeration(num_devices: int) -> tuple[tuple[tuple[int, ...], ...], np.ndarray, np.ndarray]:
    rows = tuple(p for m in range(num_devices + 1) for p in itertools.permutations(range(num_devices), m))
    order = np.full((len(rows), num_devices), -1, np.int64)
    member = np.zeros((len(rows), num_devices), np.bool_)
    for t, p in enumerate(rows):
        order[t, :len(p)] = p
        member[t, list(p)] = True
    order.flags.writeable = member.flags.writeable = False      # cached: shared by every caller
    return rows, order, member


def plans(num_devices: int) -> list[tuple[int, ...]]:
    """Every ordered subset of the devices (Σ_{m=0..K} K!/(K−m)!, 1 957 for K = 6): by size, the empty one (fly
    straight home) first, then in lexicographic order."""
    return list(_enumeration(num_devices)[0])


def plan_table(num_devices: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`plans` as arrays: (P, K) device indices padded with −1, and (P, K) membership (read-only)."""
    _, order, member = _enumeration(num_devices)
    return order, member


def serving_cells(world: World, device_cells: np.ndarray) -> np.ndarray:
    """(K, 2) lattice indices of the point with the best mean SNR to each device (ties: the nearest)."""
    return serving_lattice(world, device_cells)


def toward(i: np.ndarray, j: np.ndarray, gi: np.ndarray, gj: np.ndarray) -> np.ndarray:
    """Per row, the move from lattice point (i, j) towards (gi, gj), x first; HOVER when there
    (:func:`uav_morl.sim.uav.toward_destination`, batched)."""
    return np.select([gi > i, gi < i, gj > j, gj < j], [EAST, WEST, NORTH, SOUTH], HOVER).astype(np.int64)


class PlanFollower:
    """Flies one plan per row, all rows at once: ``act(obs, mask, rows)`` for the rows asked.

    Per row it keeps the plan (``targets``, device indices padded with −1), the devices' serving points, the plan's
    position (``index``), the slots waited at the current point without an upload, and the data left at the last
    slot it acted (an upload shows as less data left). Rows are independent: a row that is not asked keeps its
    state as it was.
    """

    def __init__(self, scenario, rows: int, patience: int = 2):
        k = scenario.num_devices
        self.s, self.patience = scenario, patience
        self.fi, self.fj = scenario.destination_index
        self.scale = scenario.length_scale
        self.targets = np.full((rows, k + 1), -1, np.int64)        # a −1 always follows the last device
        self.points = np.zeros((rows, k, 2), np.int64)
        self.index = np.zeros(rows, np.int64)
        self.waited = np.zeros(rows, np.int64)
        self.last_left = np.full((rows, k), float(scenario.initial_data))

    @classmethod
    def for_plans(cls, scenario, plan_list: list[tuple[int, ...]], points: np.ndarray,
                  left: np.ndarray | None = None, patience: int = 2) -> "PlanFollower":
        """One row per plan, every plan to the same serving points; ``left``: the data the devices hold at the
        first slot (default: full buffers)."""
        follower = cls(scenario, len(plan_list), patience)
        for row, plan in enumerate(plan_list):
            follower.assign(row, plan, points, left)
        return follower

    def assign(self, row: int, plan, points, left: np.ndarray | None = None) -> None:
        """Row ``row`` flies ``plan`` (distinct device indices) to ``points`` ((K, 2) lattice indices) from its
        start; ``left``: the data the devices hold there (default: full buffers)."""
        k = self.s.num_devices
        plan = [int(d) for d in plan]
        if len(set(plan)) != len(plan) or any(not 0 <= d < k for d in plan):
            raise ValueError(f"a plan must be distinct device indices in 0..{k - 1}, got {plan}")
        points = np.asarray(points, np.int64)
        if points.shape != (k, 2):
            raise ValueError(f"points must be ({k}, 2) lattice indices, got shape {points.shape}")
        self.targets[row] = -1
        self.targets[row, :len(plan)] = plan
        self.points[row] = points
        self.index[row] = self.waited[row] = 0
        self.last_left[row] = self.s.initial_data if left is None else np.asarray(left, np.float64)

    def plan(self, row: int) -> list[int]:
        return [int(d) for d in self.targets[row] if d >= 0]

    def act(self, obs: np.ndarray, mask: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Actions (N,) for the observations and masks of all N rows; rows not in ``rows`` (a boolean mask) get 0
        and keep their state."""
        s = self.s
        k = s.num_devices
        actions = np.zeros(len(obs), np.int64)
        r = np.flatnonzero(rows)
        if not len(r):
            return actions
        left = obs[r, _U:].reshape(len(r), k, _D)[:, :, 3].astype(np.float64) * s.initial_data
        pi = np.rint((self.fi * s.step_length - obs[r, 2] * self.scale) / s.step_length).astype(np.int64)
        pj = np.rint((self.fj * s.step_length - obs[r, 3] * self.scale) / s.step_length).astype(np.int64)
        targets, points, last_left = self.targets[r], self.points[r], self.last_left[r]
        index, waited = self.index[r], self.waited[r]
        n = np.arange(len(r))
        for _ in range(k):                                        # pass over devices emptied on the way
            t = targets[n, index]
            emptied = (t >= 0) & (left[n, np.maximum(t, 0)] <= 0)
            if not emptied.any():
                break
            index[emptied] += 1
            waited[emptied] = 0
        t = targets[n, index]
        goal = points[n, np.maximum(t, 0)]
        here = (t >= 0) & (pi == goal[:, 0]) & (pj == goal[:, 1])
        uploaded = left[n, np.maximum(t, 0)] < last_left[n, np.maximum(t, 0)]
        waited = np.where(here, np.where(uploaded, 0, waited + 1), waited)
        given_up = here & (waited > self.patience)              # out of range even here (NLoS): give it up
        index[given_up] += 1
        waited[given_up] = 0
        t = targets[n, index]
        goal = points[n, np.maximum(t, 0)]
        gi = np.where(t >= 0, goal[:, 0], self.fi)
        gj = np.where(t >= 0, goal[:, 1], self.fj)
        a = toward(pi, pj, gi, gj)
        blocked = mask[r, a] == 0                                  # the safety controller's move
        a = np.where(blocked, toward(pi, pj, np.full_like(pi, self.fi), np.full_like(pj, self.fj)), a)
        self.index[r], self.waited[r], self.last_left[r] = index, waited, left
        actions[r] = a
        return actions

    def row_state(self, row: int) -> dict:
        """Row ``row``'s plan and progress as plain data (for checkpoints)."""
        return {"order": self.plan(row), "points": self.points[row].tolist(), "index": int(self.index[row]),
                "waited": int(self.waited[row]), "last_left": self.last_left[row].tolist(),
                "patience": self.patience}

    def load_row_state(self, row: int, state: dict) -> None:
        if int(state["patience"]) != self.patience:
            raise ValueError(f"a plan saved with patience {state['patience']} cannot be flown with {self.patience}")
        self.assign(row, state["order"], state["points"], np.asarray(state["last_left"], np.float64))
        self.index[row], self.waited[row] = int(state["index"]), int(state["waited"])
