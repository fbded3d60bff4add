"""``uav-morl evaluate``: a checkpoint's metric table (greedy and stochastic, beside Naive), its front as CSV and
PNG, and its trajectories for w = (0, 1), (0.8, 0.2), (1, 0) on the city map (the paper's Fig. 3)."""

import json
import time
from pathlib import Path

import numpy as np
from rich.console import Console

from uav_morl.evaluation.fronts import EVAL_SEED_BASE, evaluate_preference_policy
from uav_morl.evaluation.report import metric_table, write_front_csv
from uav_morl.references.naive import evaluate_naive
from uav_morl.console import make_console
from uav_morl.evaluation.figures import front_figure
from uav_morl.learn.policy import MosacPolicy
from uav_morl.sim.rollout import fly
from uav_morl.scenario import DEFAULT_SCENARIO_FILE, Scenario
from uav_morl.sim.env import HarvestEnv
from uav_morl.sim.render import save_map
from uav_morl.sim.world import world_for

FIGURE_PREFERENCES = ((0.0, 1.0), (0.8, 0.2), (1.0, 0.0))


def evaluate_checkpoint(checkpoint: str | Path, out: str | Path | None = None,
                        params: str | Path = DEFAULT_SCENARIO_FILE, placements: int = 20,
                        trajectory_seed: int = 1_000_000, seed_base: int = EVAL_SEED_BASE,
                        console: Console | None = None, planner: bool = False, homing: bool = False) -> dict:
    console = console or make_console()
    checkpoint = Path(checkpoint)
    out = Path(out) if out else checkpoint.parent / f"eval-{checkpoint.stem}"
    out.mkdir(parents=True, exist_ok=True)
    scenario = Scenario.load(params)
    world = world_for(scenario)
    start = time.perf_counter()
    reports = []
    policy = MosacPolicy.load(checkpoint, scenario, greedy=True, homing=homing)
    name = policy.meta["algorithm"] + (", homing" if homing else "")
    for greedy in (True, False):
        reports.append(evaluate_preference_policy(world, policy.with_mode(greedy).act_batch,
                                                  f"{name} ({'greedy' if greedy else 'stochastic'})",
                                                  placements=placements, seed_base=seed_base))
    reports.append(evaluate_naive(world, placements=placements, seed_base=seed_base))
    if planner:
        from uav_morl.references.planner import evaluate_planner
        console.print(f"planning the {placements} placements at K = {world.scenario.num_devices} ...")
        reports.append(evaluate_planner(world, placements=placements, seed_base=seed_base))
    console.print(metric_table(reports, f"{checkpoint} on {placements} held-out placements (seeds {seed_base}+) × "
                                       f"101 preferences"))
    write_front_csv(out / "front.csv", reports)
    front_png = front_figure(out / "front.png", reports, f"{name}: fronts on {placements} held-out placements")
    # the paper's Fig. 3: trajectories for three preferences on one held-out placement (greedy)
    env = HarvestEnv(world=world)
    paths, labels, summary = [], [], []
    for w in FIGURE_PREFERENCES:
        episode = fly(env, lambda obs, mask: policy.act(obs, mask, w), seed=trajectory_seed)
        paths.append(episode.path)
        labels.append(f"w={w}: {episode.data / scenario.total_data:.0%} data, {episode.battery_used:g} battery")
        summary.append({"preference": list(w), "data": episode.data, "battery_used": episode.battery_used,
                        "steps": episode.length})
    traj_png = save_map(out / "trajectories.png", world, episode.devices, paths, labels,
                        title=f"{name} (greedy), placement seed {trajectory_seed}")
    result = {"checkpoint": str(checkpoint), "placements": placements, "seed_base": seed_base,
              "trained_steps": policy.meta["step"], "wall_s": round(time.perf_counter() - start, 1),
              "reports": {r.name: {"metrics": r.metrics, "returns": r.returns.tolist(), "data": r.data.tolist(),
                                   "battery": r.battery.tolist()} for r in reports},
              "trajectories": summary}
    if planner:
        hv = reports[-1].metrics["hypervolume"]
        result["planner_gap"] = {r.name: r.metrics["hypervolume"] / hv for r in reports[:-1]}
        console.print("hypervolume as a fraction of the planner's: " +
                      ", ".join(f"{k} {v:.1%}" for k, v in result["planner_gap"].items()))
    (out / "evaluation.json").write_text(json.dumps(result, indent=1))
    console.print(f"wrote {out / 'front.csv'}, {front_png}, {traj_png}, {out / 'evaluation.json'} "
                  f"({result['wall_s']} s)")
    return result
