"""Where the data at w = (1, 0) goes: per mission, the devices drained / partly / untouched, the slots spent with
data left but nothing collected, the battery left at arrival; the generalist (and at K = 6 the specialist) with
homing, Naive for every device, the planner's data. Placements 8e6+, used by nothing else.

    .venv/bin/python docs/results/data_end_8e6/diagnosis.py 20 > docs/results/data_end_8e6/diagnosis.txt
"""
import sys, numpy as np
from uav_morl.learn.policy import MosacPolicy
from uav_morl.references.naive import NaivePolicy
from uav_morl.references.planner import evaluate_planner
from uav_morl.scenario import Scenario
from uav_morl.sim.env import HarvestEnv
from uav_morl.sim.world import world_for

placements = int(sys.argv[1]) if len(sys.argv) > 1 else 20
base = Scenario.load("params/scenario.yaml")
gen = "params/policies/mosac_tau_generalist/policy.pt"
spec = "params/policies/mosac_tau/policy.pt"
first = world_for(base)
for k in (6, 10, 16):
    scenario = base.replace(num_devices=k)
    world = first.under(scenario)
    env = HarvestEnv(world=world)
    seeds = range(8_000_000, 8_000_000 + placements)
    planner = evaluate_planner(world, placements=placements, seed_base=8_000_000, weights=np.array([[1.0, 0.0]]))
    actors = {"generalist": MosacPolicy.load(gen, scenario, homing=True)}
    if k == 6:
        actors["specialist"] = MosacPolicy.load(spec, scenario, homing=True)
    rows = {}
    for name, pol in list(actors.items()) + [("naive", None)]:
        stats = []
        for seed in seeds:
            rule = NaivePolicy.for_scenario(scenario, k) if pol is None else None
            obs, info = env.reset(seed=seed)
            d0 = env.remaining_data().copy()
            idle = hover = 0
            done = False
            while not done:
                left = env.remaining_data().any()
                a = rule.act(obs, info["action_mask"]) if rule else pol.act(obs, info["action_mask"], (1.0, 0.0))
                hover += a == 0
                obs, r, term, trunc, info = env.step(a)
                if left and info["collected"] <= 0:
                    idle += 1
                done = term or trunc
            rem = env.remaining_data()
            stats.append((1 - rem.sum() / d0.sum(), (rem == 0).sum(), ((rem > 0) & (rem < d0)).sum(),
                          (rem == d0).sum(), idle, hover, scenario.battery_capacity - info["episode"]["battery_used"],
                          info["episode"]["length"]))
        rows[name] = np.array(stats, float)
    print(f"\nK = {k}, {placements} placements (8e6+), w = (1, 0); planner's data {planner.ends()[0]:.1%}")
    print(f"{'who':>11} | data | drained | partly | untouched | idle slots (data left, nothing collected) | hovers | battery left | slots")
    for name, s in rows.items():
        m = s.mean(0)
        print(f"{name:>11} | {m[0]:.1%} | {m[1]:.2f} | {m[2]:.2f} | {m[3]:.2f} | {m[4]:.1f} | {m[5]:.1f} | {m[6]:.1f} | {m[7]:.0f}")
