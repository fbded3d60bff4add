"""The paper's Naive rule: collect from the N closest devices, then fly to the destination (DESIGN.md §5).

It acts on observations alone, as the MOSAC policy does (so it also runs as the policy server of the node
graph): devices are taken greedily, the nearest one with data left first, N of them. The UAV flies to the
lattice point above the target and hovers while the target is reachable (ρ = 1) and holds data; a target that
stays out of range for ``patience`` slots at that point (an NLoS device under a tall building) is given up and
still counts as one of the N. After N devices it flies to p_F by the shortest route. Any move it wants that
the mask forbids is replaced by the safety controller's move towards p_F.
"""

import numpy as np

from uav_morl.evaluation.fronts import EVAL_SEED_BASE, FrontReport, evaluation_seeds, front_report, run_first_episodes
from uav_morl.sim.observation import DEVICE_FEATURES, UAV_FEATURES
from uav_morl.sim.uav import EAST, HOVER, NORTH, SOUTH, WEST
from uav_morl.sim.world import World

_D = len(DEVICE_FEATURES)
_U = len(UAV_FEATURES)


class NaivePolicy:
    """Stateful per episode: call :meth:`reset` at each new episode."""

    def __init__(self, num_targets: int, num_devices: int, step_length: float, length_scale: float,
                 patience: int = 3):
        if num_targets < 0 or num_targets > num_devices:
            raise ValueError(f"num_targets must lie in 0..{num_devices}, got {num_targets}")
        self.num_targets = num_targets
        self.num_devices = num_devices
        self.step = step_length
        self.scale = length_scale
        self.patience = patience
        self.reset()

    @classmethod
    def for_scenario(cls, scenario, num_targets: int, patience: int = 3) -> "NaivePolicy":
        return cls(num_targets, scenario.num_devices, scenario.step_length, scenario.length_scale, patience)

    def reset(self) -> None:
        self.done: list[int] = []
        self.target: int | None = None
        self.waited = 0

    def state(self) -> dict:
        """The per-episode memory, for checkpoints."""
        return {"num_targets": self.num_targets, "done": list(self.done),
                "target": -1 if self.target is None else int(self.target), "waited": self.waited}

    def load_state(self, state: dict) -> None:
        if state.get("order") is not None:
            raise ValueError(f"a Naive rule's state with an order of devices ({state['order']}): the rule takes the "
                             f"nearest device first, it flies no given order")
        self.num_targets = int(state["num_targets"])
        self.done = [int(k) for k in state["done"]]
        self.target = None if state["target"] < 0 else int(state["target"])
        self.waited = int(state["waited"])

    def act(self, obs: np.ndarray, mask: np.ndarray) -> int:
        devices = np.asarray(obs[_U:], dtype=np.float64).reshape(self.num_devices, _D)
        offset = devices[:, 0:2] * self.scale           # p_n − p^k, metres
        left = devices[:, 3] > 0
        reachable = devices[:, 5] > 0.5
        if self.target is not None and not left[self.target]:
            self._finish()
        if self.target is None and len(self.done) < self.num_targets:      # the nearest device with data left
            candidates = [k for k in range(self.num_devices) if left[k] and k not in self.done]
            if candidates:
                self.target = min(candidates, key=lambda k: float(np.hypot(*offset[k])))
        if self.target is None:
            return self._masked(self._toward(obs[2] * self.scale, obs[3] * self.scale), obs, mask)
        k = self.target
        # lattice steps from the UAV to the lattice point nearest the device
        di = int(np.round(-offset[k, 0] / self.step))
        dj = int(np.round(-offset[k, 1] / self.step))
        if reachable[k]:
            self.waited = 0
            return self._masked(HOVER, obs, mask)
        if di == 0 and dj == 0:
            self.waited += 1
            if self.waited > self.patience:
                self._finish()
                return self.act(obs, mask)
            return self._masked(HOVER, obs, mask)
        return self._masked(self._toward(di * self.step, dj * self.step), obs, mask)

    def _finish(self) -> None:
        self.done.append(self.target)
        self.target = None
        self.waited = 0

    @staticmethod
    def _toward(dx: float, dy: float) -> int:
        if abs(dx) >= abs(dy) and abs(dx) > 1e-6:
            return EAST if dx > 0 else WEST
        if abs(dy) > 1e-6:
            return NORTH if dy > 0 else SOUTH
        return HOVER

    def _masked(self, action: int, obs: np.ndarray, mask: np.ndarray) -> int:
        if mask[action]:
            return action
        # the safety controller: a move that shortens the route to p_F (always valid)
        dx, dy = obs[2] * self.scale, obs[3] * self.scale
        for a in (self._toward(dx, dy), EAST if dx > 0 else WEST, NORTH if dy > 0 else SOUTH):
            if mask[a]:
                return a
        return int(np.flatnonzero(mask)[0])


def naive_results(world: World, seeds: list[int]) -> np.ndarray:
    """The Naive rule for N = 0..K on the placements of ``seeds``: (K + 1, placements, 4) data, battery, length,
    arrived."""
    s = world.scenario
    rules = [NaivePolicy.for_scenario(s, n) for n in range(s.num_devices + 1) for _ in seeds]
    env_seeds = list(seeds) * (s.num_devices + 1)

    def act(obs, mask, running):
        return np.array([rule.act(obs[e], mask[e]) if running[e] else 0 for e, rule in enumerate(rules)])

    return run_first_episodes(world, env_seeds, act).reshape(s.num_devices + 1, len(seeds), 4)


def evaluate_naive(world: World, placements: int = 10, seed_base: int = EVAL_SEED_BASE) -> FrontReport:
    """The Naive rule for N = 0..K on the same placements: K + 1 points."""
    return front_report(world, "Naive", None, naive_results(world, evaluation_seeds(placements, seed_base)))
