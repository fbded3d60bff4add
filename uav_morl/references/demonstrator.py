"""The guided missions' demonstrator: the full-knowledge planner's tours, and the Naive family.

A mission handed to it (the trainer's ``guided_missions``) is flown, with probability ``planned`` (the config's
``guided_planned``), by the planner's tour for the mission's own preference — planned at the mission's first guided
slot from the simulator's state (:func:`uav_morl.references.tour.best_tour`: the devices' positions and the
episode's channel known, ≈ 0.1 s) and flown closed-loop by a :class:`~uav_morl.references.plans.PlanFollower` row —
and otherwise by the Naive rule for N devices, N drawn uniformly in 0..K (:class:`~uav_morl.references.naive.
NaivePolicy`). The trainer replaces a tour's action by a uniformly random valid one with probability
``planned_random`` (the config's ``guided_planned_random``), a Naive action with probability :data:`NAIVE_RANDOM`.
It implements :class:`uav_morl.learn.demonstrator.Demonstrator`.
"""

import numpy as np

from uav_morl.references.naive import NaivePolicy
from uav_morl.references.plans import PlanFollower, serving_cells
from uav_morl.references.tour import best_tour
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.world import World

#: Probability of a uniformly random valid action in a guided mission flown by the Naive family.
NAIVE_RANDOM = 0.2


class PlannedTours:
    def __init__(self, world: World, rows: int, planned: float = 1.0, planned_random: float = 0.0,
                 patience: int = 2):
        if not 0 <= planned <= 1 or not 0 <= planned_random <= 1:
            raise ValueError(f"planned and planned_random must lie in [0, 1], got {planned!r} and {planned_random!r}")
        self.world, self.s = world, world.scenario
        self.planned, self.planned_random = planned, planned_random
        self.tours = PlanFollower(self.s, rows, patience)      # the rows of planned missions
        self.toured = np.zeros(rows, np.bool_)                  # the mission is the planner's (else Naive's)
        self.pending = np.zeros(rows, np.bool_)                 # its tour is planned at its first guided slot
        self.naive: list[NaivePolicy | None] = [None] * rows

    def start(self, env: int, rng: np.random.Generator) -> None:
        if self.planned > 0 and rng.random() < self.planned:
            self.toured[env] = self.pending[env] = True
            self.tours.assign(env, [], np.zeros((self.s.num_devices, 2), np.int64))
            self.naive[env] = None
        else:
            self.toured[env] = self.pending[env] = False
            self.naive[env] = NaivePolicy.for_scenario(self.s, int(rng.integers(self.s.num_devices + 1)))

    def act(self, rows, obs, mask, state, preference):
        for e in np.flatnonzero(rows & self.pending):          # the planner's tour for this mission's w
            row = {name: getattr(state, name)[e] for name in HarvestBatch.STATE_FIELDS}
            points = serving_cells(self.world, row["device_cell"])
            self.tours.assign(e, best_tour(self.world, row, preference[e], points), points)
            self.pending[e] = False
        toured = rows & self.toured
        actions = self.tours.act(obs, mask, toured)
        for e in np.flatnonzero(rows & ~self.toured):
            actions[e] = self.naive[e].act(obs[e], mask[e])
        return actions, toured, np.where(self.toured, self.planned_random, NAIVE_RANDOM)

    def state(self) -> list[dict]:
        out = []
        for e in range(len(self.toured)):
            if self.toured[e]:
                saved = {"kind": "tour", **self.tours.row_state(e)}
                if self.pending[e]:
                    saved.update(order=None, points=None)
                out.append(saved)
            else:
                out.append(self.naive[e].state())
        return out

    def load_state(self, states: list[dict]) -> None:
        for e, saved in enumerate(states):
            self.toured[e] = saved.get("kind") == "tour"
            if self.toured[e]:
                self.naive[e] = None
                self.pending[e] = saved["order"] is None
                if self.pending[e]:
                    self.tours.assign(e, [], np.zeros((self.s.num_devices, 2), np.int64),
                                      np.asarray(saved["last_left"], np.float64))
                else:
                    self.tours.load_row_state(e, saved)
            else:
                self.pending[e] = False
                self.naive[e] = NaivePolicy.for_scenario(self.s, 0)
                self.naive[e].load_state(saved)
