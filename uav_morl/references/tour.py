"""The best tour for a preference from a mission's state: what a planned guided mission flies.

The trainer's guided missions show the critic missions that a heated-up policy almost never flies. Naive's
nearest-first rule shows the front's middle and energy end; the data end needs tours that also reach the far
devices, in a good order. This module picks, for one mission's state and preference w, the ordered subset of
the devices with data left that maximises w · (data collected / Σ D0, −battery spent / b0), with the
full-knowledge planner's knowledge (:mod:`uav_morl.references.planner`: the devices' positions, the city, the
episode's channel). Instead of flying all 1 957 plans (≈ 1.2 s), a closed-form model of each tour under the mean
channel ranks them, and only the ``shortlist`` best by the model — with the battery limit relaxed by the hover
budget, since devices in range on the way upload before the UAV reaches them — are flown closed-loop from the
mission's state (a copy of it, in a small batch); the best flown one is the tour (≈ 0.1 s a mission).
The demonstrator (:mod:`uav_morl.references.demonstrator`) then flies it in the mission as the planner flies a
plan (:class:`~uav_morl.references.plans.PlanFollower`): to each device's serving point, hovering there while it
uploads, then to p_F.

The model of a tour k_1 … k_m from lattice point p with battery b and step n:

* flight: the Manhattan lattice route p → q_{k_1} → … → q_{k_m} → p_F, where q_k is device k's serving point,
  the lattice point with the best mean SNR to it (:func:`uav_morl.references.plans.serving_cells`; the UAV
  flies over the buildings, so every lattice route is open), at ``move_cost`` per step;
* upload: at q_k, ⌈D_k / R_k⌉ slots of ``hover_cost``, R_k the Shannon rate (eq. 6) of the mean SNR there; a
  device out of range even there yields nothing, so no best tour includes it;
* feasible when the battery pays for flight and upload and the slots fit in ``max_steps − n``.

Data collected on the way (devices in range while flying) is not counted, so the model is conservative; the
flown shortlist corrects it.

Up to :data:`ENUMERATED_UP_TO` devices every ordered subset is scored (:func:`rank_tours`; 13 700 at K = 7).
Beyond, there are too many (109 601 at K = 8, 5·10¹³ at K = 16), and :func:`rank_subsets` finds each subset's
shortest order by Held-Karp's dynamic programme over subsets (2^K·K² steps: 17 M at K = 16). In the model a
subset fixes the data and the hover slots, so its shortest order is its best tour, and the subsets ranked with
their shortest orders give the same best score as every order scored (tested at K ≤ 6).
"""

import numba
import numpy as np

from uav_morl.references.plans import PlanFollower, plan_table, plans, serving_cells
from uav_morl.sim.channel import ChannelParams, path_gain_db, rate, snr_db
from uav_morl.sim.world import World


def upload_slots(world: World, device_cell: np.ndarray, device_xy: np.ndarray, remaining: np.ndarray,
                 points: np.ndarray) -> np.ndarray:
    """(K,) slots of hovering at each device's point to empty it under the mean channel; ``inf`` where the mean
    SNR there is below the threshold (out of range); 0 for an empty buffer."""
    s = world.scenario
    ch = ChannelParams.from_scenario(s)
    nj = s.lattice_shape[1]
    slots = np.zeros(len(device_cell))
    for k, (cell, (x, y)) in enumerate(zip(device_cell, np.asarray(device_xy, np.float64))):
        if remaining[k] <= 0:
            continue
        qi, qj = points[k]
        d = np.sqrt((qi * s.step_length - x) ** 2 + (qj * s.step_length - y) ** 2 + s.altitude ** 2)
        snr = snr_db(path_gain_db(float(d), bool(world.los[cell, qi * nj + qj]), 0.0, ch), ch)
        slots[k] = np.inf if snr < s.snr_threshold_db else np.ceil(remaining[k] / (rate(snr, ch) * s.slot))
    return slots


def rank_tours(world: World, position, battery: float, remaining: np.ndarray, device_cell: np.ndarray,
               device_xy: np.ndarray, preference, points: np.ndarray, step: int = 0,
               slack: float = 0.0) -> np.ndarray:
    """Indices into :func:`~uav_morl.references.plans.plans` of the tours the model allows (battery + ``slack``),
    best first.

    ``position``: the UAV's lattice indices; ``remaining``: (K,) data left; ``preference``: w = (w_data,
    w_battery); ``points``: (K, 2) the devices' serving points. Equal scores: the cheaper tour first, then the
    shorter (at w = (1, 0): the shortest routes through every device that can be emptied); the empty tour — fly
    straight to p_F — is always allowed.
    """
    s = world.scenario
    w = _weights(preference)
    remaining = np.asarray(remaining, np.float64)
    k = len(remaining)
    order, member = plan_table(k)
    slots = upload_slots(world, device_cell, device_xy, remaining, points)
    useful = (remaining > 0) & np.isfinite(slots)
    allowed = ~(member & ~useful).any(axis=1)                     # tours of devices with data that can be reached
    dist = _distances(s, position, points)                              # (K + 2, K + 2) lattice steps
    seq = np.full((len(order), k + 2), k + 1, np.int64)                 # padded with p_F (0 steps p_F → p_F)
    seq[:, 0] = 0
    seq[:, 1:k + 1] = np.where(order >= 0, order + 1, k + 1)
    steps = dist[seq[:, :-1], seq[:, 1:]].sum(axis=1)
    hover = np.where(member, np.where(useful, slots, 0.0), 0.0).sum(axis=1)
    data = member.astype(np.float64) @ np.where(useful, remaining, 0.0)
    return _best_first(s, w, steps, hover, data, member.sum(axis=1), battery, step, slack, allowed)


def _weights(preference) -> np.ndarray:
    w = np.asarray(preference, np.float64)
    if w.shape != (2,) or not np.all(np.isfinite(w)) or (w < 0).any():
        raise ValueError(f"preference must be two non-negative weights (data, battery), got {preference!r}")
    return w


def _distances(s, position, points: np.ndarray) -> np.ndarray:
    """Lattice steps between the stops of a tour: 0 the UAV, 1..m ``points``, m + 1 p_F (the UAV flies over the
    buildings, so every lattice route is open)."""
    stops = np.vstack([np.asarray(position, np.int64)[None], np.asarray(points, np.int64).reshape(-1, 2),
                       np.asarray(s.destination_index, np.int64)[None]])
    return np.abs(stops[:, None, :] - stops[None, :, :]).sum(axis=2).astype(np.int64)


def _best_first(s, w: np.ndarray, steps: np.ndarray, hover: np.ndarray, data: np.ndarray, sizes: np.ndarray,
                battery: float, step: int, slack: float, allowed: np.ndarray | None = None) -> np.ndarray:
    """Indices of the tours (given by their lattice steps, hover slots, data and device counts) that fit the
    battery and the slots left (+ ``slack``), best score w · (data / ΣD0, −spent / b0) first; equal scores: the
    cheaper, then the shorter. Tour 0, the empty one, always fits."""
    spent = s.move_cost * steps + s.hover_cost * hover
    feasible = (spent <= battery + slack + 1e-9) & (steps + hover <= s.max_steps - step + slack)
    if allowed is not None:
        feasible &= allowed
    feasible[0] = True
    score = w[0] * data / s.total_data - w[1] * spent / s.battery_capacity
    candidates = np.flatnonzero(feasible)
    return candidates[np.lexsort((sizes[candidates], spent[candidates], -np.round(score[candidates], 12)))]


#: The most devices whose ordered subsets are all scored; beyond, :func:`rank_subsets` ranks subsets.
ENUMERATED_UP_TO = 7
_UNREACHED = np.iinfo(np.int64).max // 4


@numba.njit(cache=True)
def _held_karp(dist: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shortest routes through every subset of m stops: ``dist`` (m + 2, m + 2) lattice steps, stop 0 the UAV,
    1..m the stops, m + 1 p_F. Returns, per subset S (a bit mask), the shortest route 0 → S → p_F, the stop it
    visits last, and per (S, last stop) the stop before it (−1: the first)."""
    m = dist.shape[0] - 2
    full = 1 << m
    best = np.full((full, m), _UNREACHED, np.int64)
    parent = np.full((full, m), -1, np.int64)
    for j in range(m):
        best[1 << j, j] = dist[0, j + 1]
    for subset in range(1, full):
        for j in range(m):
            if not (subset >> j) & 1 or best[subset, j] >= _UNREACHED:
                continue
            here = best[subset, j]
            for n in range(m):
                if (subset >> n) & 1:
                    continue
                grown = subset | (1 << n)
                route = here + dist[j + 1, n + 1]
                if route < best[grown, n]:
                    best[grown, n] = route
                    parent[grown, n] = j
    shortest = np.full(full, _UNREACHED, np.int64)
    last = np.full(full, -1, np.int64)
    shortest[0] = dist[0, m + 1]
    for subset in range(1, full):
        for j in range(m):
            if (subset >> j) & 1 and best[subset, j] < _UNREACHED:
                route = best[subset, j] + dist[j + 1, m + 1]
                if route < shortest[subset]:
                    shortest[subset] = route
                    last[subset] = j
    return shortest, last, parent


def _order(subset: int, last: np.ndarray, parent: np.ndarray) -> list[int]:
    """The shortest order of ``subset``'s stops, from :func:`_held_karp`'s tables."""
    order: list[int] = []
    j = int(last[subset])
    while subset:
        order.append(j)
        subset, j = subset & ~(1 << j), int(parent[subset, j])
    return order[::-1]


def rank_subsets(world: World, position, battery: float, remaining: np.ndarray, device_cell: np.ndarray,
                 device_xy: np.ndarray, preference, points: np.ndarray, step: int = 0, slack: float = 0.0,
                 count: int = 24) -> list[tuple[int, ...]]:
    """The ``count`` best tours the model allows, as :func:`rank_tours` ranks them (equal scores: the cheaper,
    then the shorter), one a subset: its shortest order (Held-Karp). The empty tour is always allowed. Any K up to
    16; the subsets are those of the devices with data that can be reached."""
    s = world.scenario
    w = _weights(preference)
    remaining = np.asarray(remaining, np.float64)
    slots = upload_slots(world, device_cell, device_xy, remaining, points)
    useful = np.flatnonzero((remaining > 0) & np.isfinite(slots))
    m = len(useful)
    shortest, last, parent = _held_karp(_distances(s, position, np.asarray(points, np.int64)[useful]))
    members = (np.arange(1 << m)[:, None] >> np.arange(m)[None, :]) & 1
    ranked = _best_first(s, w, shortest, members @ slots[useful], members @ remaining[useful], members.sum(axis=1),
                         battery, step, slack)
    return [tuple(int(useful[j]) for j in _order(int(subset), last, parent)) for subset in ranked[:int(count)]]


def fly_from(world: World, state: dict, plan_list: list[tuple[int, ...]], points: np.ndarray) -> np.ndarray:
    """Fly each plan closed-loop from one mission's state (``state``: :class:`BatchState` field → that env's
    row); returns (P, 2): data collected, battery spent. The episode's own shadowing is used: full knowledge."""
    from uav_morl.sim.batch import HarvestBatch
    from uav_morl.sim.transition import begin

    n = len(plan_list)
    batch = HarvestBatch(n, world=world)
    batch.reset(seed=0)
    for name, value in state.items():
        getattr(batch.state, name)[...] = value
    begin(np.arange(n, dtype=np.int64), *batch.state.arrays(), batch.los_tables, world.physics, *batch.rows,
          batch.obs, batch.mask)
    follower = PlanFollower.for_plans(world.scenario, plan_list, points, left=state["remaining"])
    obs, mask = batch.obs.copy(), batch.mask.copy()
    result = np.zeros((n, 2))
    running = np.ones(n, np.bool_)
    while running.any():
        obs, _, _, _, info = batch.step(follower.act(obs, mask, running))
        mask = info["action_mask"]
        for row, e in enumerate(info.get("episode_done", [])):
            if running[e]:
                result[e] = info["episode"][row][:2]
                running[e] = False
    return result


def best_tour(world: World, state: dict, preference, points: np.ndarray | None = None,
              shortlist: int = 24) -> list[int]:
    """The tour for one mission: the ``shortlist`` best by the model, flown from ``state``, the best flown.

    ``state``: the mission's :class:`~uav_morl.sim.transition.BatchState` row (``position``, ``battery``,
    ``remaining``, ``step``, ``device_cell``, ``device_xy``, ``shadowing``, ``snr_db``, ``los``);
    ``points``: the serving points (computed when not given).
    """
    s = world.scenario
    if int(shortlist) != shortlist or shortlist <= 0:
        raise ValueError(f"shortlist must be a positive integer, got {shortlist!r}")
    points = serving_cells(world, state["device_cell"]) if points is None else np.asarray(points, np.int64)
    model = (world, state["position"], float(state["battery"]), state["remaining"], state["device_cell"],
             state["device_xy"], preference, points, int(state["step"]), s.hover_cost * s.max_steps / 4)
    if s.num_devices <= ENUMERATED_UP_TO:
        everything = plans(s.num_devices)
        plan_list = [everything[t] for t in rank_tours(*model)[:int(shortlist)]]
    else:
        plan_list = rank_subsets(*model, count=int(shortlist))
    if () not in plan_list:
        plan_list.append(())
    flown = fly_from(world, state, plan_list, points)
    w = np.asarray(preference, np.float64)
    score = w[0] * flown[:, 0] / s.total_data - w[1] * flown[:, 1] / s.battery_capacity
    return list(plan_list[int(np.argmax(score))])
