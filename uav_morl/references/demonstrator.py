"""The guided missions' demonstrator: the full-knowledge planner's tours, and the Naive family.

A mission handed to it (the trainer's ``guided_missions``) is flown, with probability ``planned`` (the config's
``guided_planned``), by the planner's tour for the mission's own preference — planned at the mission's first guided
slot from the simulator's state (:func:`uav_morl.references.tour.best_tour`: the devices' positions and the
episode's channel known, ≈ 0.1 s) and flown closed-loop by a :class:`~uav_morl.references.plans.PlanFollower` row —
and otherwise by the Naive rule for N devices, N drawn uniformly in 0..K (:class:`~uav_morl.references.naive.
NaivePolicy`). A tour is flown as planned; the trainer replaces a Naive action by a uniformly random valid one with
probability :data:`NAIVE_RANDOM`.
It implements :class:`uav_morl.learn.demonstrator.Demonstrator`.

:class:`FamilyTours` does the same for a scenario family's missions (:mod:`uav_morl.sim.family`): each row is
planned and flown in its mission's own scenario — its K, battery, start, destination, data and city — on the
row's own devices of the padded batch; past K = 7 the tours are ranked by Held-Karp's programme over subsets
(:func:`uav_morl.references.tour.rank_subsets`).
"""

import numpy as np

from uav_morl.references.naive import NaivePolicy
from uav_morl.references.plans import PlanFollower, serving_cells
from uav_morl.references.tour import best_tour
from uav_morl.scenario import Scenario
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.family import Family, Mission
from uav_morl.sim.observation import observation_size
from uav_morl.sim.world import World

#: Probability of a uniformly random valid action in a guided mission flown by the Naive family.
NAIVE_RANDOM = 0.2


class PlannedTours:
    def __init__(self, world: World, rows: int, planned: float = 1.0, patience: int = 2):
        if not 0 <= planned <= 1:
            raise ValueError(f"planned must lie in [0, 1], got {planned!r}")
        self.world, self.s = world, world.scenario
        self.planned = planned
        self.tours = PlanFollower(self.s, rows, patience)      # the rows of planned missions
        self.toured = np.zeros(rows, np.bool_)                  # the mission is the planner's (else Naive's)
        self.pending = np.zeros(rows, np.bool_)                 # its tour is planned at its first guided slot
        self.naive: list[NaivePolicy | None] = [None] * rows

    def start(self, env: int, rng: np.random.Generator, mission=None) -> None:
        self.naive[env] = _drawn_rule(self.planned, rng, self.s)
        self.toured[env] = self.pending[env] = self.naive[env] is None
        if self.toured[env]:
            self.tours.assign(env, [], np.zeros((self.s.num_devices, 2), np.int64))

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
        return actions, toured, _random_chance(self.toured)

    def state(self) -> list[dict]:
        return [_saved_rule(self.tours if self.toured[e] else None, e, self.pending[e], self.naive[e])
                for e in range(len(self.toured))]

    def load_state(self, states: list[dict]) -> None:
        for e, saved in enumerate(states):
            self.toured[e] = saved.get("kind") == "tour"
            self.pending[e] = self.toured[e] and _load_tour(self.tours, e, saved, self.s.num_devices)
            self.naive[e] = None if self.toured[e] else _naive_from(self.s, saved)


class FamilyTours:
    """The guided missions' demonstrator over a family: :class:`PlannedTours`' rule, each row in its mission's own
    scenario. The trainer says which mission a row starts (``start(env, rng, mission)``); the row's observation,
    mask and simulator state are read on its mission's K devices (the batch pads them to the family's widest)."""

    def __init__(self, family: Family, rows: int, planned: float = 1.0, patience: int = 2):
        if not 0 <= planned <= 1:
            raise ValueError(f"planned must lie in [0, 1], got {planned!r}")
        self.family, self.patience = family, patience
        self.planned = planned
        self.missions: list[Mission | None] = [None] * rows
        self.tours: list[PlanFollower | None] = [None] * rows   # a planned mission's one-row follower
        self.naive: list[NaivePolicy | None] = [None] * rows
        self.pending = np.zeros(rows, np.bool_)                   # its tour is planned at its first guided slot
        self._worlds: dict[Mission, World] = {}

    def world(self, mission: Mission) -> World:
        """The mission's world (:meth:`uav_morl.sim.family.Family.world`), kept for the missions in flight."""
        if mission not in self._worlds:
            if len(self._worlds) >= 256:
                self._worlds.clear()
            self._worlds[mission] = self.family.world(mission)
        return self._worlds[mission]

    def start(self, env: int, rng: np.random.Generator, mission: Mission | None = None) -> None:
        if mission is None:
            raise ValueError("a family's demonstrator is told each mission's scenario: start(env, rng, mission)")
        self.missions[env] = mission = Mission(int(mission.num_devices), float(mission.battery_capacity),
                                               float(mission.initial_data), tuple(int(v) for v in mission.start),
                                               tuple(int(v) for v in mission.destination), int(mission.city))
        s = self.world(mission).scenario
        self.naive[env] = _drawn_rule(self.planned, rng, s)
        self.pending[env] = self.naive[env] is None
        self.tours[env] = PlanFollower(s, 1, self.patience) if self.pending[env] else None
        if self.pending[env]:
            self.tours[env].assign(0, [], np.zeros((s.num_devices, 2), np.int64))

    def act(self, rows, obs, mask, state, preference):
        actions = np.zeros(len(obs), np.int64)
        toured = np.zeros(len(obs), np.bool_)
        for e in np.flatnonzero(rows):
            world = self.world(self.missions[e])
            k = world.scenario.num_devices
            own = obs[e:e + 1, :observation_size(k)]
            if self.tours[e] is None:
                actions[e] = self.naive[e].act(own[0], mask[e])
                continue
            if self.pending[e]:                                   # the planner's tour for this mission's w
                row = _row_of(state, e, k)
                points = serving_cells(world, row["device_cell"])
                self.tours[e].assign(0, best_tour(world, row, preference[e], points), points)
                self.pending[e] = False
            actions[e] = self.tours[e].act(own, mask[e:e + 1], np.ones(1, np.bool_))[0]
            toured[e] = True
        return actions, toured, _random_chance(np.array([t is not None for t in self.tours]))

    def state(self) -> list[dict]:
        return [{**(_saved_rule(self.tours[e], 0, self.pending[e], self.naive[e]) if mission is not None
                    else {"kind": "none"}), "mission": None if mission is None else _plain(mission)}
                for e, mission in enumerate(self.missions)]

    def load_state(self, states: list[dict]) -> None:
        for e, saved in enumerate(states):
            mission = saved.get("mission")
            self.missions[e] = None if mission is None else Mission(
                int(mission[0]), float(mission[1]), float(mission[2]), tuple(mission[3]), tuple(mission[4]),
                int(mission[5]))
            self.tours[e] = self.naive[e] = None
            self.pending[e] = False
            if self.missions[e] is None:
                continue
            s: Scenario = self.world(self.missions[e]).scenario
            if saved.get("kind") == "tour":
                self.tours[e] = PlanFollower(s, 1, self.patience)
                self.pending[e] = _load_tour(self.tours[e], 0, saved, s.num_devices)
            else:
                self.naive[e] = _naive_from(s, saved)


def _random_chance(toured: np.ndarray) -> np.ndarray:
    """Each row's chance of a random action in place of its rule's: none in a planner's tour (flown as planned),
    :data:`NAIVE_RANDOM` in a Naive mission."""
    return np.where(toured, 0.0, NAIVE_RANDOM)


def _drawn_rule(planned: float, rng: np.random.Generator, scenario: Scenario) -> NaivePolicy | None:
    """A new mission's rule: ``None`` for the planner's tour (with probability ``planned``), else the Naive rule
    for N devices, N drawn uniformly in 0..K."""
    if planned > 0 and rng.random() < planned:
        return None
    return NaivePolicy.for_scenario(scenario, int(rng.integers(scenario.num_devices + 1)))


def _saved_rule(tours: PlanFollower | None, row: int, pending: bool, naive: NaivePolicy | None) -> dict:
    """A row's rule as plain data: its tour on row ``row`` of ``tours`` (the order ``None`` until it is planned),
    or its Naive rule's memory."""
    if tours is None:
        return naive.state()
    saved = {"kind": "tour", **tours.row_state(row)}
    if pending:
        saved.update(order=None, points=None)
    return saved


def _load_tour(tours: PlanFollower, row: int, saved: dict, num_devices: int) -> bool:
    """Row ``row`` of ``tours`` as :func:`_saved_rule` saved it; True when its tour is still to be planned."""
    if saved["order"] is None:
        tours.assign(row, [], np.zeros((num_devices, 2), np.int64), np.asarray(saved["last_left"], np.float64))
        return True
    tours.load_row_state(row, saved)
    return False


def _naive_from(scenario: Scenario, saved: dict) -> NaivePolicy:
    rule = NaivePolicy.for_scenario(scenario, 0)
    rule.load_state(saved)
    return rule


def _row_of(state, e: int, k: int) -> dict:
    """Row ``e`` of the batch's state on its mission's first ``k`` devices (the rest are padding)."""
    row = {name: getattr(state, name)[e] for name in HarvestBatch.STATE_FIELDS}
    for name in ("remaining", "device_cell", "device_xy", "snr_db", "los"):
        row[name] = row[name][:k]
    row["shadowing"] = row["shadowing"][:, :k]
    return row


def _plain(mission: Mission) -> list:
    return [int(mission.num_devices), float(mission.battery_capacity), float(mission.initial_data),
            [int(v) for v in mission.start], [int(v) for v in mission.destination], int(mission.city)]
