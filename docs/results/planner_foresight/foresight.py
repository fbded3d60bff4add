"""What the planner's foresight of the channel is worth: the reference planner against the same planner blind to it.

The reference planner (uav_morl/references/planner.py) chooses among its plans by flying each on the episode's own
shadowing draws, one per slot and device, which no learner can know in advance. The blind planner searches the
same plan family on the episode with every draw at 0 (the mean channel in dB), chooses each preference's plan by
the returns predicted there, and is then flown on the true episode. Both are flown closed-loop by the same
PlanFollower, and both answer from their plans only (not Naive's rules, which the protocol's reference adds).
Printed per scenario, over the placements: the protocol's hypervolume (each w's returns averaged first) and the
data at w = (1, 0), blind against foresighted.

    python docs/results/planner_foresight/foresight.py --placements 10 --seed-base 7800000 > foresight.txt
"""

import argparse
import time

import numpy as np
from gymnasium.utils import seeding

from uav_morl.evaluation.fronts import evaluation_seeds, front_report, scaled_returns
from uav_morl.evaluation.metrics import preference_grid
from uav_morl.references.legs import Episode
from uav_morl.references.planner import fly_plans, search_front
from uav_morl.references.plans import serving_cells
from uav_morl.scenario import Scenario
from uav_morl.sim.world import world_for


def answers(world, seed, weights):
    """(foresighted, blind): each w's plan flown on the true episode, (W, 4) each. The foresighted planner is
    placement_front's: its search on the true episode, its plans flown there."""
    s = world.scenario
    rng, _ = seeding.np_random(seed)
    cells, shadowing = world.draw_episode(rng)                     # the placement and draws HarvestEnv has for seed
    points = serving_cells(world, cells)
    full = fly_plans(world, seed, search_front(world, Episode.for_placement(world, cells, shadowing, points)).plans,
                     points)
    best = np.argmax(scaled_returns(s, full[:, 0], full[:, 1]) @ weights.T, axis=0)
    blind = search_front(world, Episode.for_placement(world, cells, np.zeros_like(shadowing), points))
    predicted = scaled_returns(s, np.asarray(blind.data), np.asarray(blind.battery))
    chosen = [blind.plans[i] for i in np.argmax(predicted @ weights.T, axis=0)]
    return full[best], fly_plans(world, seed, chosen, points)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--placements", type=int, default=10)
    parser.add_argument("--seed-base", type=int, default=7_800_000)
    a = parser.parse_args()
    base = Scenario.load()
    weights = preference_grid()
    data_end = int(np.argmax(weights[:, 0]))
    scenarios = [("K", k, base.replace(num_devices=k)) for k in (3, 6, 10, 16)] + \
                [("b0", b, base.replace(battery_capacity=float(b))) for b in (70, 150)]
    print(f"{a.placements} placements a scenario, seeds {a.seed_base}+; plans only (no Naive rules)")
    print("| scenario | HV foresighted | HV blind | blind / foresighted | data at w = (1, 0) foresighted | blind | "
          "blind / foresighted | seconds |")
    print("|---|---|---|---|---|---|---|---|")
    for axis, value, scenario in scenarios:
        world = world_for(scenario)
        started = time.perf_counter()
        full = np.zeros((len(weights), a.placements, 4))
        blind = np.zeros_like(full)
        for p, seed in enumerate(evaluation_seeds(a.placements, a.seed_base)):
            full[:, p], blind[:, p] = answers(world, seed, weights)
        f, b = front_report(world, "foresighted", weights, full), front_report(world, "blind", weights, blind)
        fd, bd = full[data_end, :, 0].mean() / scenario.total_data, blind[data_end, :, 0].mean() / scenario.total_data
        hf, hb = f.metrics["hypervolume"], b.metrics["hypervolume"]
        print(f"| {axis} = {value} | {hf:.4f} | {hb:.4f} | {hb / hf:.1%} | {fd:.1%} | {bd:.1%} | {bd / fd:.1%} | "
              f"{time.perf_counter() - started:.0f} |", flush=True)


if __name__ == "__main__":
    main()
