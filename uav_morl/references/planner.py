"""A full-knowledge planner: the best-known front of (data, battery) for a placement (DESIGN.md §5, issue 4).

It knows what no learner is told: the city, where the devices are and the *mean* channel (no shadowing). A plan is
an ordered subset of the devices; each device is visited at its *serving cell* — the lattice point with the best
mean SNR to it — reached by a shortest lattice route; the UAV hovers there while the device still uploads and then
moves on; after the last device it flies to p_F by a shortest route. Data from devices in range is collected on
the way, as the scheduler grants it. All Σ_{m=0..K} K!/(K−m)! plans (1 957 for K = 6) are flown closed-loop, side by
side in the batched simulator on the placement's own episode (same seed, same shadowing as every learner sees),
and the non-dominated results are the placement's front. A plan whose route the battery cannot pay for is cut
short by the safety controller like any policy.

For the evaluation protocol (W_test × placements) the planner answers each preference w on each placement with
its best plan for that w — knowing the placement — and the returns are averaged over placements as for a policy.
"""

import itertools
import time

import numpy as np

from uav_morl.evaluation.fronts import FrontReport, evaluation_seeds, indicators, run_first_episodes, EVAL_SEED_BASE
from uav_morl.evaluation.metrics import non_dominated, preference_grid
from uav_morl.sim.observation import DEVICE_FEATURES, UAV_FEATURES
from uav_morl.sim.serving import serving_lattice
from uav_morl.sim.uav import toward_destination
from uav_morl.sim.world import World

_U, _D = len(UAV_FEATURES), len(DEVICE_FEATURES)


def plans(num_devices: int) -> list[tuple[int, ...]]:
    """Every ordered subset of the devices, the empty one (fly straight home) first."""
    out: list[tuple[int, ...]] = []
    for m in range(num_devices + 1):
        out += list(itertools.permutations(range(num_devices), m))
    return out


def serving_cells(world: World, device_cells: np.ndarray) -> np.ndarray:
    """(K, 2) lattice indices of the point with the best mean SNR to each device (ties: the nearest)."""
    return serving_lattice(world, device_cells)


class PlanExecutor:
    """Flies every plan at once: ``act(obs, mask, running)`` for :func:`run_first_episodes`."""

    def __init__(self, world: World, plan_list: list[tuple[int, ...]], cells: np.ndarray, patience: int = 2):
        s = world.scenario
        self.s = s
        n, k = len(plan_list), s.num_devices
        self.targets = np.full((n, k + 1), -1, np.int64)
        for e, p in enumerate(plan_list):
            self.targets[e, :len(p)] = p
        self.cells = cells
        self.index = np.zeros(n, np.int64)
        self.waited = np.zeros(n, np.int64)
        self.last_left = np.full((n, k), s.initial_data)
        self.patience = patience
        self.fi, self.fj = s.destination_index
        self.scale = s.length_scale

    def act(self, obs: np.ndarray, mask: np.ndarray, running: np.ndarray) -> np.ndarray:
        s = self.s
        n = len(obs)
        k = s.num_devices
        left = obs[:, _U:].reshape(n, k, _D)[:, :, 3].astype(np.float64) * s.initial_data
        pi = np.rint((self.fi * s.step_length - obs[:, 2] * self.scale) / s.step_length).astype(np.int64)
        pj = np.rint((self.fj * s.step_length - obs[:, 3] * self.scale) / s.step_length).astype(np.int64)
        actions = np.zeros(n, np.int64)
        for e in np.flatnonzero(running):
            for _ in range(k + 1):                       # skip targets that are already empty
                t = self.targets[e, self.index[e]]
                if t < 0 or left[e, t] > 0:
                    break
                self.index[e] += 1
                self.waited[e] = 0
            t = self.targets[e, self.index[e]]
            gi, gj = (self.cells[t] if t >= 0 else (self.fi, self.fj))
            if t >= 0 and (pi[e], pj[e]) == (gi, gj):
                uploaded = left[e, t] < self.last_left[e, t]
                self.waited[e] = 0 if uploaded else self.waited[e] + 1
                if self.waited[e] > self.patience:        # out of range even here (NLoS): give it up
                    self.index[e] += 1
                    self.waited[e] = 0
                    t = self.targets[e, self.index[e]]
                    gi, gj = (self.cells[t] if t >= 0 else (self.fi, self.fj))
            a = toward_destination(pi[e], pj[e], gi, gj)       # towards the goal, x first; HOVER when there
            if mask[e, a] == 0:                              # the safety controller's move
                a = toward_destination(pi[e], pj[e], self.fi, self.fj)
            actions[e] = a
        self.last_left = left
        return actions


def placement_front(world: World, seed: int, plan_list: list[tuple[int, ...]] | None = None) -> dict:
    """Every plan flown on the episode of ``seed``: returns (P, 2) normalised and the non-dominated ones."""
    s = world.scenario
    plan_list = plan_list or plans(s.num_devices)
    from gymnasium.utils import seeding
    rng, _ = seeding.np_random(seed)
    device_cells, _ = world.draw_episode(rng)                        # the placement HarvestEnv draws for seed
    cells = serving_cells(world, device_cells)
    executor = PlanExecutor(world, plan_list, cells)
    started = time.perf_counter()
    result = run_first_episodes(world, [seed] * len(plan_list), executor.act)
    returns = np.stack([result[:, 0] / s.total_data, -result[:, 1] / s.battery_capacity], axis=1)
    return {"returns": returns, "data": result[:, 0], "battery": result[:, 1], "arrived": result[:, 3],
            "plans": plan_list, "front": non_dominated(returns), "seconds": time.perf_counter() - started}


def evaluate_planner(world: World, placements: int = 10, seed_base: int = EVAL_SEED_BASE,
                     weights: np.ndarray | None = None) -> FrontReport:
    """The planner under the evaluation protocol: per w and placement its best plan for w, averaged."""
    s = world.scenario
    weights = preference_grid() if weights is None else np.asarray(weights, np.float64)
    seeds = evaluation_seeds(placements, seed_base)
    chosen = np.zeros((len(weights), placements, 4))
    seconds = []
    for p, seed in enumerate(seeds):
        r = placement_front(world, seed)
        seconds.append(r["seconds"])
        best = np.argmax(r["returns"] @ weights.T, axis=0)             # (W,) the best plan for each w
        chosen[:, p, 0], chosen[:, p, 1] = r["data"][best], r["battery"][best]
        chosen[:, p, 3] = r["arrived"][best]
    data, battery = chosen[..., 0].mean(axis=1), chosen[..., 1].mean(axis=1)
    returns = np.stack([data / s.total_data, -battery / s.battery_capacity], axis=1)
    report = FrontReport("Planner", weights, returns, data, battery, chosen[..., 3].mean(axis=1),
                         indicators(returns, weights))
    report.metrics["seconds_per_placement"] = float(np.mean(seconds))
    return report
