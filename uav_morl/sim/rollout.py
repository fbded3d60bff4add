"""Flying one episode of a single environment with any policy ``act(obs, mask) -> action``."""

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from uav_morl.sim.env import HarvestEnv


@dataclass
class Episode:
    data: float                  # data units collected
    battery_used: float          # battery units spent
    length: int                  # slots
    vector_return: np.ndarray    # normalised (data fraction, −battery fraction)
    path: np.ndarray             # (length + 1, 2) UAV positions, m
    devices: np.ndarray          # (K, 2) device positions, m
    remaining: np.ndarray        # (K,) data left at the end
    arrived: bool
    actions: list[int] = field(default_factory=list)


def fly(env: HarvestEnv, act: Callable[[np.ndarray, np.ndarray], int], seed: int | None = None,
        options: dict | None = None, reset: Callable[[], None] | None = None) -> Episode:
    """Reset ``env`` with ``seed`` and fly until the episode ends."""
    obs, info = env.reset(seed=seed, options=options)
    if reset is not None:
        reset()
    actions = []
    terminated = truncated = False
    while not (terminated or truncated):
        action = int(act(obs, info["action_mask"]))
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
    totals = info["episode"]
    return Episode(totals["data"], totals["battery_used"], totals["length"], totals["return"], env.path_xy(),
                   env.device_positions(), env.remaining_data(), terminated, actions)
