"""The full-knowledge planner: seconds per placement and the front's hypervolume, K = 3 to 16.

    python benchmarks/bench_planner.py [--ks 3,6,8,10,12,16] [--placements 10] [--seed-base 1000000]

Goal (DESIGN.md §5): at most 10 s per placement up to K = 16 on the project's 2-core machine. Where every plan
can be flown (K ≤ 6) the search is compared with that (``enumerated_front``): the ratio of their times, and per
placement the difference of the fronts' hypervolumes and whether the fronts are the same. Wall and process CPU
seconds are both printed, with the load average, since the machine is shared. Each K's first placement is
preceded by an untimed one (compiled code loaded from the cache).
"""

import argparse
import os
import time

import numpy as np

from uav_morl.evaluation.fronts import EVAL_SEED_BASE, evaluation_seeds
from uav_morl.evaluation.metrics import hypervolume, non_dominated
from uav_morl.references.planner import enumerated_front, placement_front
from uav_morl.scenario import Scenario
from uav_morl.sim.world import world_for

ENUMERATED_UP_TO = 6


def timed(run, *args):
    wall, cpu = time.perf_counter(), time.process_time()
    out = run(*args)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def same_front(a, b) -> bool:
    """Equal up to the last bits of a sum (the same uploads added in another order)."""
    a, b = non_dominated(np.round(a, 9)), non_dominated(np.round(b, 9))
    return a.shape == b.shape and np.array_equal(a, b)


def bench(k: int, seeds: list[int]) -> dict:
    world = world_for(Scenario.load().replace(num_devices=k))
    placement_front(world, seeds[0] - 1)
    rows = []
    for seed in seeds:
        r, wall, cpu = timed(placement_front, world, seed)
        row = {"wall": wall, "cpu": cpu, "hv": hypervolume(r["front"]), "states": r["states"], "legs": r["legs"],
               "plans": len(r["plans"])}
        if k <= ENUMERATED_UP_TO:
            every, e_wall, e_cpu = timed(enumerated_front, world, seed)
            row |= {"e_wall": e_wall, "e_cpu": e_cpu, "dhv": row["hv"] - hypervolume(every["front"]),
                    "same": same_front(r["front"], every["front"])}
        rows.append(row)
    return {key: np.array([row[key] for row in rows]) for key in rows[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ks", default="3,6,8,10,12,16")
    parser.add_argument("--placements", type=int, default=10)
    parser.add_argument("--seed-base", type=int, default=EVAL_SEED_BASE)
    args = parser.parse_args()
    seeds = evaluation_seeds(args.placements, args.seed_base)
    print(f"{args.placements} placements from seed {args.seed_base}; load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores")
    print(f"{'K':>3} {'wall s mean/max':>16} {'cpu s mean/max':>15} {'hypervolume':>11} {'states':>8} "
          f"{'legs':>9} {'plans':>5} | {'every plan s':>12} {'time ratio':>10} {'same':>5} {'max |dHV|':>9}")
    for k in (int(v) for v in args.ks.split(",")):
        b = bench(k, seeds)
        wall, cpu = b["wall"], b["cpu"]
        line = (f"{k:>3} {wall.mean():>8.2f}/{wall.max():<7.2f} {cpu.mean():>7.2f}/{cpu.max():<7.2f}"
                f" {b['hv'].mean():>11.4f} {b['states'].mean():>8.0f} {b['legs'].mean():>9.0f}"
                f" {b['plans'].mean():>5.0f}")
        if "dhv" in b:
            line += (f" | {b['e_wall'].mean():>12.2f} {b['wall'].mean() / b['e_wall'].mean():>10.2f}"
                     f" {int(b['same'].sum()):>2}/{len(b['same']):<2} {np.abs(b['dhv']).max():>9.1e}")
            line += "\n    hypervolume differences per placement: " + " ".join(f"{d:.1e}" for d in b["dhv"])
        print(line, flush=True)
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
