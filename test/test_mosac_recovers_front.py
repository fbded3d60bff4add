"""On a small two-objective MDP with a known Pareto front, MOSAC recovers it (HV within 5 %).

The corridor: cells 0..5; in cell i the agent either *stops* (terminal reward (t_i, 0) with the concave
treasure t_i = sqrt(i / 5)) or *walks on* (reward (0, −0.1)). Stopping in cell i returns (t_i, −0.1·i); every
cell is Pareto optimal and, t being concave, each is the best stop for some linear preference, so one
preference-conditioned agent must learn all six behaviours. γ = 1 would make the discounted and undiscounted
fronts equal; γ = 0.99 is close enough for the 5 % margin. It is run in float32, with bf16 matrix products
(``precision: bfloat16``) and with those and the losses compiled (``compile_losses``): each must learn the front.
"""

import numpy as np
import pytest
import torch

from uav_morl.evaluation.metrics import hypervolume, preference_grid
from uav_morl.learn.mosac import Mosac, MosacHyperparameters
from uav_morl.learn.replay import ReplayBuffer

CELLS = 6
STOP, WALK = 0, 1
STEP_COST = 0.1


def treasure(i: int) -> float:
    return float(np.sqrt(i / (CELLS - 1)))


def observe(i: int) -> np.ndarray:
    obs = np.zeros(CELLS, np.float32)
    obs[i] = 1.0
    return obs


def mask_of(i: int) -> np.ndarray:
    return np.array([True, i < CELLS - 1])


def step(i: int, action: int):
    if action == STOP:
        return i, np.array([treasure(i), 0.0]), True
    return i + 1, np.array([0.0, -STEP_COST]), False


def rollout(agent: Mosac, w: np.ndarray) -> np.ndarray:
    i, total, done = 0, np.zeros(2), False
    while not done:
        a = int(agent.act(torch.from_numpy(observe(i))[None], torch.tensor(w, dtype=torch.float32)[None],
                          torch.from_numpy(mask_of(i))[None], greedy=True))
        i, r, done = step(i, a)
        total += r
    return total


# bf16 products with the compiled losses (eager bf16 updates: test_mosac_losses.py, against float32)
@pytest.mark.parametrize("precision, compiled", [("float32", False), ("bfloat16", True)])
def test_mosac_recovers_the_corridor_front(precision, compiled):
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    agent = Mosac(CELLS, 2, 2, MosacHyperparameters(hidden=[64, 64], gamma=0.99, critic_lr=1e-3, actor_lr=1e-3,
                                                     alpha_lr=1e-3, polyak=0.02, initial_alpha=0.05,
                                                     precision=precision, compile_losses=compiled), seed=0)
    buffer = ReplayBuffer(20_000, CELLS, 2, 2, seed=0)
    # exploration: every stop cell is tried, uniformly at random
    for _ in range(2_000):
        stop_at = rng.integers(CELLS)
        i = 0
        while True:
            a = STOP if i == stop_at else WALK
            j, r, done = step(i, a)
            buffer.add(observe(i)[None], [a], r[None], observe(j)[None], [done], mask_of(i)[None], mask_of(j)[None])
            i = j
            if done:
                break
    for _ in range(2_500):
        agent.update(buffer.sample(64), entropy_fraction=0.1)
    true_front = np.array([[treasure(i), -STEP_COST * i] for i in range(CELLS)])
    found = np.array([rollout(agent, w) for w in preference_grid()])
    reference = np.array([0.0, -1.0])
    assert hypervolume(found, reference) >= 0.95 * hypervolume(true_front, reference)
    # preference changes behaviour: pure energy stops at once, pure data walks to the end
    assert np.allclose(rollout(agent, np.array([0.0, 1.0])), [0.0, 0.0])
    assert np.allclose(rollout(agent, np.array([1.0, 0.0])), true_front[-1])
