"""A full-knowledge planner: the best-known front of (data, battery) for a placement (DESIGN.md §5).

It knows what no learner is told: the city, where the devices are and the mean channel. A plan is an ordered
subset of the devices (:mod:`uav_morl.references.plans`), flown closed-loop by
:class:`~uav_morl.references.plans.PlanFollower`: to each device's *serving cell* — the lattice point with the
best mean SNR to it — by a shortest lattice route, hovering there while it uploads, then to p_F; devices in
range upload on the way, as the scheduler grants; a plan whose route the battery cannot pay for is cut short by
the safety controller like any policy. Plans are flown on the placement's own episode (same seed, same
shadowing as every learner sees), and the non-dominated results are the placement's front.

**Search.** There are Σ_{m=0..K} K!/(K−m)! plans (1 957 at K = 6, 109 601 at K = 8, 5·10¹³ at K = 16), so
they are not all flown; :func:`enumerated_front` does that, the reference at small K. A plan is its *legs* — the
flight towards one device until the rule moves on (:mod:`uav_morl.references.legs`) — so plans are grown leg by
leg from p_I, as in Held-Karp's dynamic programme over subsets: a *state* (a plan's beginning, flown) is keyed by
the set of devices done (emptied or given up), where the UAV is, and whether it gave a device up in this slot;
it is extended by a leg to each device not done, and by the leg home, which ends a plan.

Why not Held-Karp, or a routing solver (OR-Tools, PyVRP), on the closed-form tour model (route length plus hover
slots at the mean rate, :func:`uav_morl.references.tour.rank_tours`): there a subset fixes the data and its order
the route, but what the model leaves out decides the closed-loop front — data collected on the way (an emptied
device is passed over: the route cuts a corner), routes that cross p_F and end there, the safety controller,
shadowing deciding whether a device passed by is emptied. On 30 placements at K = 6 the best modelled order per
subset gave the front of all plans on 12 (hypervolume loss 0.003 on average, 0.018 at most); every order at the
three least modelled batteries of its subset on 28, flying more than 3·2^K plans (200 000 at K = 16). So each
leg is flown by the simulator's own slot with the episode's draws, compiled: the states are exact, and the
objective is no sum of arc costs for a solver.

**Plan family (the front is exact over it).** Every plan grown this way whose beginnings all survive two rules:
(1) *slack*: among states with the same key, one is dropped when another has at least ``slack_battery`` more
battery left and at least ``slack_data``·D0 more data; (2) *bound*: one is dropped when no rest of its plan can
reach the front — not even collecting everything left in the devices it can still reach (through a point where
the device's SNR reaches Σ in some slot, then to p_F, within the battery and slots left) at the least battery
that takes — given the plans already found. Rule (2) never changes the front. Rule (1) is the family's one
restriction: the state dropped is behind by both slacks at the same key, but at another slot, so with other
shadowing draws ahead of it. Plans never list a device already done (listing it would change no flight but one
move after a give-up). Every state is flown, so the front over the family is exact; its plans are flown again
closed-loop in the batched simulator, and those results are the front. With the default slacks it equals the
front of all plans on every placement compared: 340 at K = 3..7 (benchmarks/bench_planner.py compares K ≤ 6;
test_planner.py checks placements where a smaller slack, or the best modelled order per subset, missed).

For the evaluation protocol (W_test × placements) the planner answers each preference w on each placement with
its best front plan for w — knowing the placement — or with one of Naive's rules where that scores more for w
(:func:`evaluate_planner`), and the returns are averaged over placements as for a policy.
"""

import time
from dataclasses import dataclass

import numba
import numpy as np
from gymnasium.utils import seeding

from uav_morl.evaluation.fronts import (EVAL_SEED_BASE, FrontReport, evaluation_seeds, front_report,
                                       run_first_episodes, scaled_returns)
from uav_morl.evaluation.metrics import non_dominated, preference_grid
from uav_morl.references.legs import ENDED, Episode, Legs, fly_legs
from uav_morl.references.naive import naive_results
from uav_morl.references.plans import PlanFollower, plans, serving_cells
from uav_morl.sim.world import World

#: States expanded per call of the compiled leg flight (bounds the memory of a search step).
CHUNK = 4096
#: Data units by which a plan found must exceed a state's best case to rule it out (sums of the same uploads
#: in another order differ in the last bits).
ROUNDING = 1e-6


@dataclass(frozen=True)
class Search:
    """The plan family's slacks (see the module docstring): a state is dropped only when another with the same key
    has ``slack_battery`` battery units more left and ``slack_data``·D0 more data."""

    slack_battery: float = 1.0
    """Battery units; 1 is two hover slots."""
    slack_data: float = 0.4
    """Fraction of one device's buffer D0 (0.1 missed part of the front of all plans on 4 of 260 placements at
    K = 5, 6; 0.4 on none)."""
    patience: int = 2
    """Slots without an upload at a serving point before the rule gives the device up (PlanFollower's)."""


def placement_front(world: World, seed: int, search: Search = Search()) -> dict:
    """The planner's front on the episode of ``seed``: the non-dominated plans of the family, flown closed-loop.

    Returns the flown plans' returns (P, 2) normalised, data, battery, arrival, the plans, the front and the
    seconds (search and flight); and the search's result (``searched``: :class:`Found`) and counts.
    """
    s = world.scenario
    started = time.perf_counter()
    rng, _ = seeding.np_random(seed)
    device_cells, shadowing = world.draw_episode(rng)               # the placement and draws HarvestEnv has for seed
    points = serving_cells(world, device_cells)
    episode = Episode.for_placement(world, device_cells, shadowing, points)
    found = search_front(world, episode, search)
    result = fly_plans(world, seed, found.plans, points, search.patience)
    return _front_dict(s, result, found.plans, time.perf_counter() - started) | {
        "searched": found, "states": found.states, "legs": found.legs}


def enumerated_front(world: World, seed: int) -> dict:
    """Every plan (:func:`~uav_morl.references.plans.plans`) flown closed-loop on the episode of ``seed``: the
    reference the search is checked against at small K (1 957 plans at K = 6)."""
    started = time.perf_counter()
    rng, _ = seeding.np_random(seed)
    device_cells, _ = world.draw_episode(rng)
    plan_list = plans(world.scenario.num_devices)
    result = fly_plans(world, seed, plan_list, serving_cells(world, device_cells))
    return _front_dict(world.scenario, result, plan_list, time.perf_counter() - started)


def fly_plans(world: World, seed: int, plan_list: list[tuple[int, ...]], points: np.ndarray,
              patience: int = 2) -> np.ndarray:
    """Each plan flown closed-loop on the episode of ``seed``, side by side: (P, 4) data, battery, length, arrived."""
    follower = PlanFollower.for_plans(world.scenario, plan_list, points, patience=patience)
    return run_first_episodes(world, [seed] * len(plan_list), follower.act)


def _front_dict(s, result: np.ndarray, plan_list, seconds: float) -> dict:
    returns = scaled_returns(s, result[:, 0], result[:, 1])
    return {"returns": returns, "data": result[:, 0], "battery": result[:, 1], "arrived": result[:, 3],
            "flown": result, "plans": plan_list, "front": non_dominated(returns), "seconds": seconds}


@dataclass
class Found:
    """The search's front: its plans by data, what each ends with (data, battery used) and the work done."""

    plans: list[tuple[int, ...]]
    data: np.ndarray
    battery: np.ndarray
    states: int
    """States kept (prefixes extended)."""
    legs: int
    """Legs flown."""


def search_front(world: World, episode: Episode, search: Search = Search()) -> Found:
    """The non-dominated plans of the family (see the module docstring) on ``episode``."""
    s, ph = world.scenario, world.physics
    k = s.num_devices
    slack = (search.slack_battery, search.slack_data * s.initial_data)
    pools: dict[int, list[tuple[Legs, np.ndarray, np.ndarray]]] = {0: [(Legs.start(s), np.array([-1]), np.array([-1]))]}
    parents, vias = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    front = _Front()
    stored = legs_flown = 0
    for m in range(k + 1):                       # every leg to a device adds it to the done set: m only grows
        if m not in pools:
            continue
        pool = pools.pop(m)
        states = Legs.concatenate([p[0] for p in pool])
        parent, via = np.concatenate([p[1] for p in pool]), np.concatenate([p[2] for p in pool])
        keep = np.flatnonzero(~_hopeless(front, states, episode, s))
        keep = keep[_undominated(states.take(keep), *slack)]
        states, ids = states.take(keep), np.arange(stored, stored + len(keep))
        parents.append(parent[keep])
        vias.append(via[keep])
        stored += len(keep)
        for lo in range(0, len(keep), CHUNK):
            part = states.take(slice(lo, lo + CHUNK))
            rows, targets = _extensions(part.done, k)
            ends, outcome, _ = fly_legs(part, rows, targets, episode, ph, search.patience)
            legs_flown += len(rows)
            over = outcome == ENDED
            front.add(ends.data[over], s.battery_capacity - ends.battery[over], ids[lo + rows[over]], targets[over])
            go = np.flatnonzero(~over)
            go = go[~_hopeless(front, ends.take(go), episode, s)]
            done_count = _popcount(ends.done[go])
            for c in np.unique(done_count):
                sel = go[done_count == c]
                pools.setdefault(int(c), []).append((ends.take(sel), ids[lo + rows[sel]], targets[sel]))
    parent, via = np.concatenate(parents), np.concatenate(vias)
    plan_list = [_plan(parent, via, int(label), int(target)) for label, target in zip(front.label, front.target)]
    return Found(plan_list, front.data, front.used, stored, legs_flown)


def _extensions(done: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """For each state, a leg to every device not done and the leg home (−1): (rows, targets)."""
    open_ = ((done[:, None] >> np.arange(k)) & 1) == 0
    rows, targets = np.nonzero(open_)
    home = np.arange(len(done))
    return np.concatenate([rows, home]), np.concatenate([targets, np.full(len(done), -1)])


def _hopeless(front: "_Front", states: Legs, episode: Episode, s) -> np.ndarray:
    """States that no rest of their plan can take to the front: every best case is matched by a plan found.

    A rest of the plan of M moves collects at most what is left in the devices whose ``reach`` from here is at most
    M (it must pass where they can be served) and spends at least M moves; M runs over the route home and the
    reaches of the devices the battery can still pay for: a staircase of K + 1 best cases. A plan cut at
    ``max_steps`` need not reach p_F, so the bound is kept to states that arrive before (every slot costs at least
    the cheaper of a move and a hover).
    """
    out = np.zeros(len(states.data), np.bool_)
    if len(front.data) and len(out):
        u = states.position[:, 0] * s.lattice_shape[1] + states.position[:, 1]
        _staircase(u, states.position, states.battery, states.step, states.remaining, states.data, episode.reach,
                   front.data, front.used, s.destination_index[0], s.destination_index[1], s.move_cost,
                   s.hover_cost, s.battery_capacity, s.max_steps, ROUNDING, out)
    return out


@numba.njit(cache=True)
def _staircase(u, position, battery, step, remaining, data, reach, front_data, front_used, fi, fj, move_cost,
               hover_cost, capacity, max_steps, rounding, out):
    k_count = remaining.shape[1]
    moves = np.empty(k_count)
    gain = np.empty(k_count)
    for n in range(u.shape[0]):
        if step[n] + battery[n] / min(move_cost, hover_cost) >= max_steps:
            continue
        home = abs(position[n, 0] - fi) + abs(position[n, 1] - fj)
        moves_left = min(np.floor(battery[n] / move_cost), max_steps - step[n])
        c = 0
        for k in range(k_count):                                   # the devices it can pay for, by reach
            if remaining[n, k] > 0.0 and reach[k, u[n]] <= moves_left:
                m, r = max(float(reach[k, u[n]]), float(home)), remaining[n, k]
                a = c
                while a > 0 and moves[a - 1] > m:
                    moves[a], gain[a] = moves[a - 1], gain[a - 1]
                    a -= 1
                moves[a], gain[a] = m, r
                c += 1
        total = data[n]
        hopeless = True
        for a in range(c + 1):
            m = float(home) if a == 0 else moves[a - 1]
            if a > 0:
                total += gain[a - 1]
            if a < c and moves[a] == m:                           # the same M collects the next one too
                continue
            first = np.searchsorted(front_data, total + rounding)
            if first >= front_data.shape[0] or front_used[first] > capacity - battery[n] + move_cost * m:
                hopeless = False
                break
        out[n] = hopeless


class _Front:
    """The non-dominated finished plans so far: data, battery used, and the plan as (state, last leg's target)."""

    def __init__(self):
        self.data, self.used = np.zeros(0), np.zeros(0)
        self.label, self.target = np.zeros(0, np.int64), np.zeros(0, np.int64)

    def add(self, data, used, label, target) -> None:
        data, used = np.concatenate([self.data, data]), np.concatenate([self.used, used])
        label, target = np.concatenate([self.label, label]), np.concatenate([self.target, target])
        order = np.lexsort((-data, used))                        # used ascending, then data descending (stable)
        best = np.maximum.accumulate(np.concatenate([[-np.inf], data[order]]))[:-1]
        keep = order[data[order] > best]                         # more data than every cheaper (or as cheap) plan
        keep = keep[np.argsort(data[keep], kind="stable")]
        self.data, self.used, self.label, self.target = data[keep], used[keep], label[keep], target[keep]

    def beats(self, data, used) -> np.ndarray:
        """Whether a plan found so far has at least ``data`` (and a rounding margin more) and at most ``used``."""
        if not len(self.data):
            return np.zeros(len(data), np.bool_)
        first = np.searchsorted(self.data, data + ROUNDING)                # the cheapest with more data
        found = first < len(self.data)
        cheapest = self.used[np.minimum(first, len(self.data) - 1)]
        return found & (cheapest <= used)


def _undominated(states: Legs, slack_battery: float, slack_data: float) -> np.ndarray:
    """Indices of the states that no state of the same key beats by both slacks (ties: the first stays)."""
    order = np.lexsort((np.arange(len(states.data)), -states.data, -states.battery, states.fresh,
                        states.position[:, 1], states.position[:, 0], states.done))
    key = np.stack([states.done, states.position[:, 0], states.position[:, 1], states.fresh], axis=1)[order]
    starts = np.flatnonzero(np.concatenate([[True], (key[1:] != key[:-1]).any(axis=1)]))
    keep = _slack_sweep(order, starts, states.battery, states.data, slack_battery, slack_data)
    return np.sort(order[keep])


@numba.njit(cache=True)
def _slack_sweep(order, starts, battery, data, slack_battery, slack_data):
    """Per group (``order[starts[g]:starts[g + 1]]``, battery descending): keep a state unless one with at least
    ``slack_battery`` more battery has at least ``slack_data`` more data (prefix maxima and a binary search)."""
    n = order.shape[0]
    keep = np.zeros(n, np.bool_)
    best = np.empty(n)
    for g in range(starts.shape[0]):
        lo = starts[g]
        hi = starts[g + 1] if g + 1 < starts.shape[0] else n
        for r in range(lo, hi):
            best[r] = data[order[r]] if r == lo else max(best[r - 1], data[order[r]])
        for r in range(lo, hi):
            i = order[r]
            # the states of this group with battery >= battery[i] + slack_battery come first: find how many
            a, b = lo, r
            while a < b:
                mid = (a + b) // 2
                if battery[order[mid]] >= battery[i] + slack_battery:
                    a = mid + 1
                else:
                    b = mid
            keep[r] = a == lo or best[a - 1] < data[i] + slack_data
    return keep


def _popcount(x: np.ndarray) -> np.ndarray:
    x = x.copy()
    count = np.zeros_like(x)
    while x.any():
        count += x & 1
        x >>= 1
    return count


def _plan(parent: np.ndarray, via: np.ndarray, label: int, target: int) -> tuple[int, ...]:
    """The devices a plan lists: the targets of its legs, from the state tree (−1: the leg home)."""
    seq = [target] if target >= 0 else []
    while label >= 0 and via[label] >= 0:
        seq.append(int(via[label]))
        label = int(parent[label])
    return tuple(seq[::-1])


def evaluate_planner(world: World, placements: int = 10, seed_base: int = EVAL_SEED_BASE,
                     weights: np.ndarray | None = None) -> FrontReport:
    """The planner under the evaluation protocol: per w and placement the best for w of its front plans and of
    Naive's K + 1 rules flown on the same episode, averaged over the placements.

    Naive's rules lie outside the plan family: Naive hovers above its target, not at the target's serving cell,
    and gives a device up on other terms. On 8 of 10 placements at K = 6 (seeds 3 000 000+) one of them scored
    more than every plan for some w (fly to the device, upload on the way, hover less), so the reference takes
    them too: it is the best known answer, never below Naive's for any w on any placement.
    ``seconds_per_placement`` is the plan search's and flight's (Naive's flights, all placements at once, left
    out)."""
    s = world.scenario
    weights = preference_grid() if weights is None else np.asarray(weights, np.float64)
    seeds = evaluation_seeds(placements, seed_base)
    naive = naive_results(world, seeds)                                  # (K + 1, placements, 4)
    chosen = np.zeros((len(weights), placements, 4))
    seconds = []
    for p, seed in enumerate(seeds):
        r = placement_front(world, seed)
        seconds.append(r["seconds"])
        answers = np.concatenate([r["flown"], naive[:, p]])             # (plans + K + 1, 4)
        best = np.argmax(scaled_returns(s, answers[:, 0], answers[:, 1]) @ weights.T, axis=0)   # (W,) for each w
        chosen[:, p] = answers[best]
    report = front_report(world, "Planner", weights, chosen)
    report.metrics["seconds_per_placement"] = float(np.mean(seconds))
    return report
