"""Simulator throughput: single-environment steps/s, batched env-steps/s, reset cost.

    python benchmarks/bench_sim.py [--num-envs 256] [--seconds 3] [--family params/family.yaml]

Goals on the project's 2-core machine: batched ≥ 500 000 env-steps/s at N = 256, single step
≤ 30 µs, reset ≤ 1 ms; a batch of the family's missions (mixed K, batteries, endpoints and cities, every row
padded to the family's largest K) ≥ 300 000 env-steps/s at N = 256, beside the one-scenario batch in the same
process. Actions are uniformly random among the valid ones (drawn outside the timing); a batch's time includes its
auto-resets.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.env import HarvestEnv
from uav_morl.sim.family import Family

FAMILY_FILE = Path(__file__).resolve().parent.parent / "params" / "family.yaml"


def _valid_random(rng: np.random.Generator, mask: np.ndarray) -> np.ndarray:
    scores = rng.random(mask.shape) * mask
    return scores.argmax(axis=-1)


def bench_single(seconds: float) -> tuple[float, float]:
    env = HarvestEnv()
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=0)
    steps, step_time = 0, 0.0
    resets, reset_time = 0, 0.0
    deadline = time.perf_counter() + seconds
    while time.perf_counter() < deadline:
        action = int(_valid_random(rng, info["action_mask"]))
        t0 = time.perf_counter()
        obs, _, terminated, truncated, info = env.step(action)
        step_time += time.perf_counter() - t0
        steps += 1
        if terminated or truncated:
            t0 = time.perf_counter()
            obs, info = env.reset()
            reset_time += time.perf_counter() - t0
            resets += 1
    return step_time / steps, reset_time / max(resets, 1)


def bench_batch(num_envs: int, seconds: float, family: Family | None = None) -> float:
    batch = HarvestBatch(num_envs, family=family)
    rng = np.random.default_rng(0)
    _, info = batch.reset(seed=0)
    mask = info["action_mask"]
    steps, elapsed = 0, 0.0
    while elapsed < seconds:
        actions = _valid_random(rng, mask)
        t0 = time.perf_counter()
        _, _, _, _, info = batch.step(actions)
        elapsed += time.perf_counter() - t0
        mask = info["action_mask"]
        steps += 1
    return steps * num_envs / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--family", default=str(FAMILY_FILE), help="scenario family file ('' to skip)")
    args = parser.parse_args()
    family = Family.load(args.family) if args.family else None
    bench_single(0.2), bench_batch(8, 0.2)  # compile and warm up
    if family is not None:
        bench_batch(8, 0.2, family)
    step, reset = bench_single(args.seconds)
    rate = bench_batch(args.num_envs, args.seconds)
    print(f"single env step : {step * 1e6:8.1f} µs  ({1 / step:,.0f} steps/s)   goal ≤ 30 µs")
    print(f"single env reset: {reset * 1e6:8.1f} µs                       goal ≤ 1000 µs")
    print(f"batched N={args.num_envs:<5d}: {rate:,.0f} env-steps/s              goal ≥ 500,000")
    if family is not None:
        mixed = bench_batch(args.num_envs, args.seconds, family)
        print(f"family  N={args.num_envs:<5d}: {mixed:,.0f} env-steps/s              goal ≥ 300,000 "
              f"(K {family.num_devices[0]}..{family.num_devices[1]}, {len(family.city_files)} cities; "
              f"{mixed / rate:.2f}× one scenario)")


if __name__ == "__main__":
    main()
