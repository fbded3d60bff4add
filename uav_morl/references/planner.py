"""A full-knowledge planner: the best-known front of (data, battery) for a placement (DESIGN.md §5).

It knows what no learner is told: the city, where the devices are and the *mean* channel (no shadowing). A plan is
an ordered subset of the devices (:mod:`uav_morl.references.plans`); each device is visited at its *serving cell* —
the lattice point with the best mean SNR to it — reached by a shortest lattice route; the UAV hovers there while
the device still uploads and then moves on; after the last device it flies to p_F by a shortest route. Data from
devices in range is collected on the way, as the scheduler grants it. All Σ_{m=0..K} K!/(K−m)! plans (1 957 for
K = 6) are flown closed-loop, side by side in the batched simulator on the placement's own episode (same seed,
same shadowing as every learner sees),
and the non-dominated results are the placement's front. A plan whose route the battery cannot pay for is cut
short by the safety controller like any policy.

For the evaluation protocol (W_test × placements) the planner answers each preference w on each placement with
its best plan for that w — knowing the placement — and the returns are averaged over placements as for a policy.
"""

import time

import numpy as np

from uav_morl.evaluation.fronts import FrontReport, evaluation_seeds, indicators, run_first_episodes, EVAL_SEED_BASE
from uav_morl.evaluation.metrics import non_dominated, preference_grid
from uav_morl.references.plans import PlanFollower, plans, serving_cells
from uav_morl.sim.world import World


def placement_front(world: World, seed: int, plan_list: list[tuple[int, ...]] | None = None) -> dict:
    """Every plan flown on the episode of ``seed``: returns (P, 2) normalised and the non-dominated ones."""
    s = world.scenario
    plan_list = plan_list or plans(s.num_devices)
    from gymnasium.utils import seeding
    rng, _ = seeding.np_random(seed)
    device_cells, _ = world.draw_episode(rng)                        # the placement HarvestEnv draws for seed
    follower = PlanFollower.for_plans(s, plan_list, serving_cells(world, device_cells))
    started = time.perf_counter()
    result = run_first_episodes(world, [seed] * len(plan_list), follower.act)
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
