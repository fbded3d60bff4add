"""Who flies the guided missions, as the trainer sees it: the :class:`Demonstrator` protocol.

With ``guided_missions`` > 0 a share of the training missions is flown by a demonstrator instead of π^τ: off-policy
data of missions a heated-up policy seldom flies (the critics still evaluate π). The learner does not know how a
demonstrator decides. The one that ships flies the full-knowledge planner's tours
(:class:`uav_morl.references.demonstrator.PlannedTours`, or :class:`~uav_morl.references.demonstrator.
FamilyTours` for a scenario family's missions); the driver that starts a run builds it for the config
(:func:`uav_morl.drivers.training.demonstrator_for`) and hands it to the trainer.
"""

from typing import Protocol

import numpy as np

from uav_morl.sim.family import Mission
from uav_morl.sim.transition import BatchState


class Demonstrator(Protocol):
    """A rule per mission, batched over the trainer's N parallel scenarios."""

    def start(self, env: int, rng: np.random.Generator, mission: Mission | None = None) -> None:
        """A mission starts in scenario ``env``: choose the rule that would fly it, drawing from ``rng`` (the trainer's
        behaviour generator, whose state the trainer saves: a resumed run draws the same). ``mission``: its scenario
        as the batch drew it (a family's demonstrator needs it; one scenario's may ignore it)."""

    def act(self, rows: np.ndarray, obs: np.ndarray, mask: np.ndarray, state: BatchState,
            preference: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Decisions for the scenarios ``rows`` (a boolean (N,) mask) from their observations, masks, simulator
        state (the demonstrator may know more than the policy) and the missions' preferences. Returns (N,) arrays:
        the actions; which of them a tour planned with full knowledge flew (what ``self_imitation_source:
        planned`` learns from); and per scenario the probability that the trainer replaces the action by a
        uniformly random valid one. Entries outside ``rows`` are ignored."""

    def state(self) -> list[dict]:
        """Each scenario's rule and its progress as plain data, for the trainer's checkpoint."""

    def load_state(self, states: list[dict]) -> None:
        """Restore what :meth:`state` returned."""
