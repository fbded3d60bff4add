"""Training configuration: every hyperparameter, typed and documented, read from ``params/*.yaml``.

Configs are ROS 2 parameter files (section ``mosac_trainer`` or ``/**``), like the scenario, and are validated
at load: an unknown key or a bad value fails naming the key and the value.
"""

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uav_morl.learn.mosac import PRECISIONS, MosacHyperparameters
from uav_morl.learn.networks import DEVICE_ORDERS
from uav_morl.ros_params import node_parameters

TRAINER_NODE = "mosac_trainer"


class ConfigError(ValueError):
    """A training parameter with an invalid value."""


@dataclass(frozen=True)
class TrainConfig(MosacHyperparameters):
    """The agent's hyperparameters (inherited from :class:`MosacHyperparameters`) and the trainer's."""

    name: str = "mosac-tau"
    """Run label (appears in logs and plots)."""
    scenario: str = "scenario.yaml"
    """Scenario parameter file, relative to this config's folder."""
    seed: int = 0
    """Seeds networks, preferences, replay sampling and the training placements."""
    total_steps: int = 500_000
    """Environment steps (summed over the parallel scenarios)."""
    num_envs: int = 16
    """Scenarios collected in parallel by the batched simulator."""
    warmup_steps: int = 5_000
    """Steps collected before the first update, by ``warmup_policy``."""
    warmup_policy: str = "uniform"
    """``uniform``: uniformly random valid actions; ``naive``: the Naive rule with a random N per episode, each
    action replaced by a uniformly random valid one with probability ``warmup_random``."""
    warmup_random: float = 0.2
    """Probability of a random valid action inside a ``naive`` warm-up episode."""
    exploring_starts: float = 0.0
    """Fraction of training episodes that start from a random state (lattice point, feasible battery, partly
    drained buffers) instead of p_I (see :class:`uav_morl.sim.batch.HarvestBatch`); evaluation always starts at p_I."""
    guided_missions: float = 0.0
    """Fraction of training missions (after the warm-up) flown by the Naive family — N drawn per mission, each action
    replaced by a random valid one with probability ``warmup_random`` — instead of π^τ. Off-policy data of missions
    that fly home with battery to spare; the critic still evaluates π."""
    guided_random_order: float = 0.0
    """Share of the guided missions (and of a ``naive`` warm-up's) that visit N devices drawn at random, in a random
    order, instead of Naive's nearest first: tours that start with a far device, which a nearest-first rule never
    flies. Tried in session 5 for the data end, which misses far devices, and not kept: it lowered the held-out
    hypervolume (README, "Tried and not kept")."""
    guided_planned: float = 0.0
    """Share of the guided missions (and of a ``naive`` warm-up's) flown by the full-knowledge planner's tour for the
    mission's own preference (:func:`uav_morl.references.tour.best_tour`: the devices' positions and the episode's
    channel known, ≈ 0.1 s of planning per mission) instead of the Naive family: demonstrations of tours through
    far devices in a good order, which neither a nearest-first rule nor a heated-up policy flies. Checked first,
    so ``guided_random_order`` applies to the rest."""
    guided_planned_random: float = 0.2
    """Probability of a random valid action in a mission flown by the planner's tour (``guided_planned``; the
    Naive family's missions keep ``warmup_random``). The default, 0.2, is what the planned runs of sessions 7–8
    flew (``warmup_random``'s value): with it the planner's tour at w = (1, 0) collects 80.3 % of the data on the
    20 held-out placements instead of 97.0 % — below the policy's own data end, so self-imitation had little to
    imitate there. At 0 the tours are the planner's demonstrations as planned (closed-loop: collection still
    follows the episode's channel)."""
    planned_data_end: float = 0.0
    """Share of the missions flown by the planner's tour (``guided_planned``) that are flown, and planned, for a
    preference at the data end — w_data drawn uniformly in [0.9, 1] — instead of the mission's D_W draw. The data
    end is where the policy falls short of the planner (it misses whole devices at w = (1, 0)), and at D_W only one
    planned mission in ten is flown there. 0 draws nothing, so earlier runs resume bit for bit."""
    self_imitation_source: str = "all"
    """Which missions self-imitation learns from (with ``self_imitation`` or ``self_imitation_critic`` > 0):
    ``all`` arrived missions (Oh et al. 2018), or only the ``planned`` ones — the guided missions flown by the
    planner's tour (``guided_planned``), so that the actor imitates, and the critics are bounded below by, the
    planner's demonstrations where they beat the critics' value, and nothing of the heated-up behaviour."""
    behaviour_concentration: float = 1.0
    """Dirichlet concentration of the preference each training mission is flown at (Alg. 1 step 5): 1 is D_W, uniform
    on the simplex (the paper); below 1 the draws crowd the simplex's corners, so more of the replay comes from
    missions flown for the fronts' ends (w = (1, 0) and (0, 1)). The updates' J preferences stay uniform. Tried in
    session 6 at 0.5 for the data end and not kept: inside the seed spread of the shipped config (README)."""
    n_step: int = 1
    """Rewards summed per critic target (1: the paper's eq. (20); n > 1: the n-step target, see
    :mod:`uav_morl.learn.replay`). Online training only."""
    updates_per_step: float = 1.0
    """Gradient updates per environment step (the paper's protocol: 1)."""
    batch_size: int = 256
    """Transitions per update; each is paired with J preferences, so an update sees batch × J rows."""
    buffer_size: int = 500_000
    entropy_start: float = 0.3
    """Target entropy H0 at the start, as a fraction of the largest entropy a state allows (H_max = log |A|)."""
    entropy_end: float = 0.3
    """H_final, the same fraction at the end of the decay."""
    entropy_decay_steps: int = 100_000
    """Environment steps over which the target entropy decays linearly."""
    temperature_start: float = 1.0
    """τ0 of the heated-up softmax π^τ (behaviour only)."""
    temperature_end: float = 1.0
    """τ_final."""
    temperature_decay_steps: int = 100_000
    """μ_τ, environment steps of the linear decay of τ."""
    eval_every: int = 10_000
    """Environment steps between evaluations (W_test × held-out placements)."""
    eval_placements: int = 10
    """Held-out placements per evaluation."""
    checkpoint_every: int = 20_000
    threads: int = 2
    """torch intra-op threads."""

    def __post_init__(self) -> None:
        positive_int = ("total_steps", "num_envs", "batch_size", "buffer_size", "num_preferences", "eval_every",
                        "eval_placements", "checkpoint_every", "threads", "n_step", "entropy_decay_steps",
                        "temperature_decay_steps")
        for key in positive_int:
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ConfigError(f"training parameter {key!r} must be a positive integer, got {value!r}")
        for key in ("warmup_steps", "seed"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ConfigError(f"training parameter {key!r} must be a non-negative integer, got {value!r}")
        for key in ("critic_lr", "actor_lr", "alpha_lr", "polyak", "initial_alpha", "updates_per_step",
                    "temperature_start", "temperature_end", "behaviour_concentration"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ConfigError(f"training parameter {key!r} must be a positive number, got {value!r}")
        for key in ("self_imitation", "self_imitation_critic", "demonstration", "demonstration_margin"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ConfigError(f"training parameter {key!r} must be a non-negative number, got {value!r}")
        for key in ("critic_layer_norm", "compile_losses", "self_imitation_own_preference", "serving_points",
                    "entropy_backup"):
            if not isinstance(getattr(self, key), bool):
                raise ConfigError(f"training parameter {key!r} must be true or false, got {getattr(self, key)!r}")
        if self.device_order not in DEVICE_ORDERS:
            raise ConfigError(f"training parameter 'device_order' must be one of {', '.join(DEVICE_ORDERS)}, got "
                              f"{self.device_order!r}")
        if self.self_imitation_source not in ("all", "planned"):
            raise ConfigError(f"training parameter 'self_imitation_source' must be 'all' or 'planned', got "
                              f"{self.self_imitation_source!r}")
        if self.self_imitation_source == "planned" and self.imitates and not (
                self.guided_planned > 0 and self.guided_missions > 0):
            raise ConfigError("training parameter 'self_imitation_source' = 'planned' needs planned missions: "
                              f"guided_missions = {self.guided_missions!r} and guided_planned = "
                              f"{self.guided_planned!r} must both be positive")
        if self.demonstration > 0 and not (self.self_imitation_own_preference and self.imitates
                                           and self.self_imitation_source == "planned"):
            raise ConfigError(f"training parameter 'demonstration' = {self.demonstration!r} clones the planner's "
                              "tours at their own preferences: it needs self_imitation_source = 'planned' (got "
                              f"{self.self_imitation_source!r}), self_imitation_own_preference = true (got "
                              f"{self.self_imitation_own_preference!r}) and self_imitation or self_imitation_critic "
                              f"> 0 (got {self.self_imitation!r}, {self.self_imitation_critic!r})")
        if self.demonstration_margin > 0 and self.demonstration == 0:
            raise ConfigError(f"training parameter 'demonstration_margin' = {self.demonstration_margin!r} shapes the "
                              "demonstration term, which is off: set demonstration > 0")
        if self.precision not in PRECISIONS:
            raise ConfigError(f"training parameter 'precision' must be one of {', '.join(PRECISIONS)}, got "
                              f"{self.precision!r}")
        if self.warmup_policy not in ("uniform", "naive"):
            raise ConfigError(f"training parameter 'warmup_policy' must be 'uniform' or 'naive', got "
                              f"{self.warmup_policy!r}")
        if not 0 <= self.exploring_starts <= 1:
            raise ConfigError(f"training parameter 'exploring_starts' must lie in [0, 1], got "
                              f"{self.exploring_starts!r}")
        if not 0 <= self.guided_missions <= 1:
            raise ConfigError(f"training parameter 'guided_missions' must lie in [0, 1], got "
                              f"{self.guided_missions!r}")
        if not 0 <= self.guided_planned <= 1:
            raise ConfigError(f"training parameter 'guided_planned' must lie in [0, 1], got {self.guided_planned!r}")
        if not 0 <= self.guided_random_order <= 1:
            raise ConfigError(f"training parameter 'guided_random_order' must lie in [0, 1], got "
                              f"{self.guided_random_order!r}")
        if not 0 <= self.warmup_random <= 1:
            raise ConfigError(f"training parameter 'warmup_random' must lie in [0, 1], got {self.warmup_random!r}")
        if not 0 <= self.planned_data_end <= 1:
            raise ConfigError(f"training parameter 'planned_data_end' must lie in [0, 1], got "
                              f"{self.planned_data_end!r}")
        if self.planned_data_end > 0 and not (self.guided_planned > 0 and self.guided_missions > 0):
            raise ConfigError(f"training parameter 'planned_data_end' = {self.planned_data_end!r} needs planned "
                              f"missions: guided_missions = {self.guided_missions!r} and guided_planned = "
                              f"{self.guided_planned!r} must both be positive")
        if not 0 <= self.guided_planned_random <= 1:
            raise ConfigError(f"training parameter 'guided_planned_random' must lie in [0, 1], got "
                              f"{self.guided_planned_random!r}")
        if (isinstance(self.actor_average, bool) or not isinstance(self.actor_average, (int, float))
                or not 0 <= self.actor_average < 1):
            raise ConfigError(f"training parameter 'actor_average' must lie in [0, 1), got {self.actor_average!r}")
        if not 0 <= self.gamma <= 1:   # 1 is sound here: every mission ends within max_steps slots
            raise ConfigError(f"training parameter 'gamma' must lie in [0, 1], got {self.gamma!r}")
        if not 0 < self.polyak <= 1:
            raise ConfigError(f"training parameter 'polyak' must lie in (0, 1], got {self.polyak!r}")
        for key in ("entropy_start", "entropy_end"):
            if not 0 <= getattr(self, key) <= 1:
                raise ConfigError(f"training parameter {key!r} must be a fraction of H_max in [0, 1], got "
                                  f"{getattr(self, key)!r}")
        lag = (self.n_step - 1) * self.num_envs
        if self.n_step > 1 and (self.warmup_steps <= lag or self.buffer_size <= lag):
            raise ConfigError(f"training parameter 'n_step' = {self.n_step} needs warmup_steps and buffer_size above "
                              f"(n_step − 1) × num_envs = {lag}, got {self.warmup_steps} and {self.buffer_size}")
        if not self.hidden or not all(isinstance(h, int) and h > 0 for h in self.hidden):
            raise ConfigError(f"training parameter 'hidden' must be a list of positive widths, got {self.hidden!r}")
        if self.seed + self.num_envs >= 1_000_000:
            raise ConfigError(f"training parameter 'seed' = {self.seed} would reach the evaluation seeds (1e6)")

    def hyperparameters(self) -> MosacHyperparameters:
        return MosacHyperparameters(**{f.name: getattr(self, f.name) for f in dataclasses.fields(MosacHyperparameters)})

    def temperature(self, step: int) -> float:
        """τ at an environment step: linear from τ0 to τ_final over μ_τ steps (Sec. III-D)."""
        return linear(self.temperature_start, self.temperature_end, step, self.temperature_decay_steps)

    def entropy_fraction(self, step: int) -> float:
        """Target entropy (fraction of the state's H_max) at an environment step: H0 → H_final, linearly."""
        return linear(self.entropy_start, self.entropy_end, step, self.entropy_decay_steps)

    def parameters(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, values: dict[str, Any]) -> "TrainConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f"unknown training parameter {unknown[0]!r} (value {values[unknown[0]]!r})")
        return cls(**values)

    @classmethod
    def load(cls, path: str | Path) -> "TrainConfig":
        return cls.from_mapping(node_parameters(path, TRAINER_NODE))


def linear(start: float, end: float, step: int, duration: int) -> float:
    fraction = min(max(step / duration, 0.0), 1.0)
    return start + (end - start) * fraction
