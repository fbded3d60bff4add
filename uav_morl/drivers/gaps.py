"""``uav-morl gaps``: where a policy falls short of what its scenario allows, measured placement by placement.

Three measurements on held-out placements (seeds from ``seed_base``):

* **the data end**: the data share at w = (1, 0), the policy's beside the planner's on the same placements;
* **the way home**: in the missions flown at each preference of ``preferences`` that empty every buffer, the
  battery spent from the slot the last buffer empties to the end, beyond the shortest lattice route home from
  where the UAV then is (more than ``slack`` units is a detour);
* **Naive's points**: the placements where the policy's own front (greedy, W_test) misses one of Naive's K + 1
  points (no front point at least as good in both objectives).
"""

import json
from pathlib import Path

import numpy as np

from uav_morl.evaluation.fronts import evaluate_preference_policy
from uav_morl.evaluation.metrics import covered
from uav_morl.learn.policy import MosacPolicy
from uav_morl.references.naive import evaluate_naive
from uav_morl.references.planner import evaluate_planner
from uav_morl.scenario import Scenario
from uav_morl.sim.env import HarvestEnv
from uav_morl.sim.uav import battery_to_destination
from uav_morl.sim.world import world_for

PREFERENCES = ((1.0, 0.0), (0.8, 0.2), (0.5, 0.5))


def way_home(env: HarvestEnv, act, seed: int) -> dict | None:
    """Fly one mission; once every buffer is empty, the battery it spends beyond the shortest route home (None when
    the mission leaves data behind)."""
    s = env.scenario
    obs, info = env.reset(seed=seed)
    emptied_at = None
    done = False
    while not done:
        if emptied_at is None and not env.remaining_data().any():
            emptied_at = (env.battery, battery_to_destination(*s.lattice_index(env.uav_xy), *s.destination_index,
                                                              s.move_cost))
        obs, _, terminated, truncated, info = env.step(int(act(obs, info["action_mask"])))
        done = terminated or truncated
    if emptied_at is None and not env.remaining_data().any():      # the last slot emptied it
        emptied_at = (env.battery, 0.0)
    if emptied_at is None:
        return None
    battery_then, shortest = emptied_at
    return {"spent": battery_then - env.battery, "shortest": shortest, "arrived": bool(terminated)}


def gaps(checkpoint: str | Path, scenario: Scenario, placements: int, seed_base: int,
         preferences=PREFERENCES, slack: float = 5.0, homing: bool = False) -> dict:
    world = world_for(scenario)
    policy = MosacPolicy.load(checkpoint, scenario, greedy=True, homing=homing)
    seeds = list(range(seed_base, seed_base + placements))
    env = HarvestEnv(world=world)
    out: dict = {"checkpoint": str(checkpoint), "placements": placements, "seed_base": seed_base, "slack": slack,
                 "homing": homing}
    # the policy's front placement by placement: its data end (averaged, as one evaluation of them all would) and,
    # below, Naive's points it misses
    fronts = [evaluate_preference_policy(world, policy.act_batch, "policy", placements=1, seed_base=seed)
              for seed in seeds]
    planner = evaluate_planner(world, placements=placements, seed_base=seed_base)
    out["data_end"] = {"policy": float(np.mean([r.ends()[0] for r in fronts])), "planner": planner.ends()[0]}
    # the way home
    homes = {}
    for w in preferences:
        flown = [way_home(env, lambda o, m: policy.act(o, m, w), seed) for seed in seeds]
        emptied = [f for f in flown if f is not None]
        extra = [f["spent"] - f["shortest"] for f in emptied]
        homes[f"{w[0]:g},{w[1]:g}"] = {"emptied": len(emptied), "detours": sum(e > slack for e in extra),
                                       "most_extra": max(extra, default=0.0),
                                       "mean_extra": float(np.mean(extra)) if extra else 0.0}
    out["way_home"] = homes
    # Naive's points, placement by placement
    missed = [seed for seed, report in zip(seeds, fronts)
              if not covered(report.front(), evaluate_naive(world, placements=1, seed_base=seed).returns).all()]
    out["naive_points_missed"] = {"placements": len(missed), "seeds": missed}
    return out


def write(out: str | Path, result: dict) -> Path:
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1))
    return path
