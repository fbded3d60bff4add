"""The paper's evaluation protocol (Sec. IV-A, DESIGN.md §4) for any policy, on held-out placements.

For every test preference w in W_test (101 weights) and every evaluation placement (seeds disjoint from
training), one episode is flown; J^π_w is the undiscounted vector return averaged over the placements. The
episodes run side by side in one :class:`~uav_morl.sim.batch.HarvestBatch`, with the same placements (same
seeds) for every policy, so fronts are compared on equal terms.
"""

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from uav_morl.evaluation.metrics import expected_utility, hypervolume, max_utility, non_dominated, preference_grid, \
    sparsity
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.world import World

#: Evaluation placements use seeds from here on; training seeds must stay below.
EVAL_SEED_BASE = 1_000_000

BatchPolicy = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""act(obs (N, D), mask (N, A), preference (N, M)) -> actions (N,)."""


@dataclass
class FrontReport:
    """Mean returns per preference (or per rule) and the indicators of the resulting front."""

    name: str
    weights: np.ndarray | None   # (W, 2) test preferences, None for a rule family such as Naive
    returns: np.ndarray          # (W, 2) mean normalised vector return (data fraction, −battery fraction)
    data: np.ndarray             # (W,) mean data collected, data units
    battery: np.ndarray          # (W,) mean battery used, battery units
    arrived: np.ndarray          # (W,) fraction of episodes that reached p_F
    metrics: dict[str, float] = field(default_factory=dict)

    def front(self) -> np.ndarray:
        return non_dominated(self.returns)

    def ends(self) -> tuple[float, float]:
        """The figures a shipped policy's targets are set on: the data share at w = (1, 0), the battery units at
        w = (0, 1)."""
        if self.weights is None:
            raise ValueError(f"{self.name}: a rule family has no preferences, so no ends of the simplex")
        return (float(self.returns[np.argmax(self.weights[:, 0]), 0]),
                float(self.battery[np.argmax(self.weights[:, 1])]))


def indicators(returns: np.ndarray, weights: np.ndarray | None) -> dict[str, float]:
    front = non_dominated(returns)
    out = {"hypervolume": hypervolume(front), "sparsity": sparsity(front),
           "eu_max": max_utility(front, preference_grid()), "front_size": float(len(front))}
    if weights is not None:
        out["eum"] = expected_utility(returns, weights)
    return out


def evaluation_seeds(count: int, base: int = EVAL_SEED_BASE) -> list[int]:
    return [base + p for p in range(count)]


def run_first_episodes(world: World, seeds: list[int],
                       act: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]) -> np.ndarray:
    """Fly one episode per entry of ``seeds`` side by side; returns (N, 4): data, battery used, length, arrived.

    ``act(obs, mask, running)`` gets the boolean vector of envs still in their first episode.
    """
    batch = HarvestBatch(len(seeds), world=world)
    obs, info = batch.reset(seed=seeds)
    mask = info["action_mask"]
    result = np.zeros((len(seeds), 4))
    running = np.ones(len(seeds), dtype=bool)
    while running.any():
        actions = act(obs, mask, running)
        obs, _, terminated, truncated, info = batch.step(actions)
        mask = info["action_mask"]
        if "episode_done" in info:
            for row, e in enumerate(info["episode_done"]):
                if running[e]:
                    result[e, :3] = info["episode"][row]
                    result[e, 3] = terminated[e]
                    running[e] = False
    return result


def evaluate_preference_policy(world: World, act: BatchPolicy, name: str, placements: int = 10,
                               weights: np.ndarray | None = None, seed_base: int = EVAL_SEED_BASE) -> FrontReport:
    """J^π_w for every w in ``weights`` (default W_test), averaged over ``placements`` held-out placements."""
    weights = preference_grid() if weights is None else np.asarray(weights, dtype=np.float64)
    seeds = evaluation_seeds(placements, seed_base)
    env_weights = np.repeat(weights, placements, axis=0).astype(np.float32)   # env = (weight, placement)
    env_seeds = seeds * len(weights)
    result = run_first_episodes(world, env_seeds, lambda obs, mask, running: act(obs, mask, env_weights))
    return front_report(world, name, weights, result.reshape(len(weights), placements, 4))


def scaled_returns(s, data: np.ndarray, battery: np.ndarray) -> np.ndarray:
    """(…, 2) vector returns of missions that collected ``data`` and spent ``battery`` in scenario ``s``: data over
    ΣD0, minus battery over b0 (DESIGN §3)."""
    return np.stack([np.asarray(data) / s.total_data, -np.asarray(battery) / s.battery_capacity], axis=-1)


def front_report(world: World, name: str, weights, result: np.ndarray) -> FrontReport:
    """A front from (W, placements, 4) results (data, battery, length, arrived): each w's mean over placements."""
    s = world.scenario
    data, battery = result[..., 0].mean(axis=1), result[..., 1].mean(axis=1)
    returns = scaled_returns(s, data, battery)
    return FrontReport(name, weights, returns, data, battery, result[..., 3].mean(axis=1),
                       indicators(returns, weights))
