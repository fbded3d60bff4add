"""Training configuration: every hyperparameter, typed and documented, read from ``params/*.yaml``.

Configs are ROS 2 parameter files (section ``mosac_trainer`` or ``/**``), like the scenario, and are validated
at load by one table (:data:`RULES`, a check per key) and two cross-field rules: an unknown key or a bad value
fails naming the key and the value.
"""

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, NamedTuple

from uav_morl import UserError
from uav_morl.evaluation.fronts import EVAL_SEED_BASE
from uav_morl.learn.arithmetic import AUTO, PRECISIONS
from uav_morl.learn.mosac import MosacHyperparameters
from uav_morl.learn.networks import DEVICE_ORDERS, ENCODERS
from uav_morl.ros_params import node_parameters

TRAINER_NODE = "mosac_trainer"


class ConfigError(UserError, ValueError):
    """A training parameter with an invalid value (``uav-morl`` says it in one line, exit status 2)."""


@dataclass(frozen=True)
class TrainConfig(MosacHyperparameters):
    """The agent's hyperparameters (inherited from :class:`MosacHyperparameters`) and the trainer's."""

    name: str = "mosac-tau"
    """Run label (appears in logs and plots)."""
    scenario: str = "scenario.yaml"
    """Scenario parameter file, relative to this config's folder."""
    family: str = ""
    """A scenario family file (:mod:`uav_morl.sim.family`), relative to this config's folder: each mission's
    scenario is drawn from it, and ``scenario`` is where the policy is evaluated. Empty: ``scenario`` alone."""
    seed: int = 0
    """Seeds networks, preferences, replay sampling and the training placements."""
    total_steps: int = 500_000
    """Environment steps (summed over the parallel scenarios)."""
    num_envs: int = 16
    """Scenarios collected in parallel by the batched simulator."""
    warmup_steps: int = 5_000
    """Steps collected before the first update, by uniformly random valid actions (with ``start_from``: by the
    actor it starts from)."""
    start_from: str = ""
    """A policy checkpoint, relative to this config's folder, whose actor a new run starts from instead of fresh
    weights: its online actor where it carries one, its averaged actor as the average. The critics, α and the
    replay start afresh (the checkpoint holds none of them). Empty: fresh weights."""
    critic_warmup_updates: int = 0
    """Updates, after the warm-up, in which only the critics learn (the actor and α held): with ``start_from``, the
    critics first learn the loaded actor's values before the actor follows them."""
    exploring_starts: float = 0.0
    """Fraction of training episodes that start from a random state (lattice point, feasible battery, partly
    drained buffers) instead of p_I (see :class:`uav_morl.sim.batch.HarvestBatch`); evaluation always starts at p_I."""
    guided_missions: float = 0.0
    """Fraction of training missions (after the warm-up) flown by the trainer's demonstrator instead of π^τ
    (:class:`uav_morl.learn.demonstrator.Demonstrator`): off-policy data of missions a heated-up policy seldom
    flies; the critic still evaluates π."""
    guided_planned: float = 0.0
    """Share of the guided missions flown by the full-knowledge planner's tour for the mission's own preference
    (:func:`uav_morl.references.tour.best_tour`: the devices' positions and the episode's channel known, ≈ 0.1 s of
    planning per mission), flown as planned (closed-loop: collection still follows the episode's channel):
    demonstrations of tours through far devices in a good order, which neither a nearest-first rule nor a heated-up
    policy flies. The rest are flown by the Naive family (N drawn per mission, each action replaced by a random valid
    one with probability 0.2)."""
    self_imitation_source: str = "all"
    """Which missions self-imitation learns from (with ``self_imitation`` or ``self_imitation_critic`` > 0):
    ``all`` arrived missions (Oh et al. 2018), or only the ``planned`` ones — the guided missions flown by the
    planner's tour (``guided_planned``), so that the actor imitates, and the critics are bounded below by, the
    planner's demonstrations where they beat the critics' value, and nothing of the heated-up behaviour."""
    updates_per_step: float = 1.0
    """Gradient updates per environment step (the paper's protocol: 1)."""
    batch_size: int = 256
    """Transitions per update; each is paired with J preferences, so an update sees batch × J rows."""
    buffer_size: int = 500_000
    """Replay capacity in transitions (the oldest are overwritten)."""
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
    """Environment steps between writes of policy.pt and trainer_state.pt."""
    threads: int | str = "auto"
    """torch intra-op threads of the training process (set by the driver that runs it:
    :func:`uav_morl.drivers.training.train`), or ``auto``: the cores this process may use (two runs side by side:
    ``--threads 1`` each; see :mod:`uav_morl.learn.arithmetic`)."""

    def __post_init__(self) -> None:
        for key, rule in RULES.items():
            value = getattr(self, key)
            if not rule.holds(value):
                raise ConfigError(f"training parameter {key!r} must be {rule.description}, got {short(value)}")
        if self.self_imitation_source == "planned" and self.imitates and not (
                self.guided_planned > 0 and self.guided_missions > 0):
            raise ConfigError("training parameter 'self_imitation_source' = 'planned' needs planned missions: "
                              f"guided_missions = {short(self.guided_missions)} and guided_planned = "
                              f"{short(self.guided_planned)} must both be positive")
        if self.family and self.encoder == "mlp":
            raise ConfigError(f"training parameter 'family' = {short(self.family)} needs a set function: encoder "
                              f"'set' or 'pooled', not 'mlp' (the fixed layout reads one K)")
        if self.critic_layer_norm and self.encoder != "mlp":
            raise ConfigError(f"training parameter 'critic_layer_norm' = true applies to the mlp critics only: "
                              f"encoder {self.encoder!r} has no layer normalisation, so it must be false")
        if self.family and self.exploring_starts > 0:
            raise ConfigError(f"training parameter 'family' = {short(self.family)} starts each mission at its "
                              f"scenario's p_I: exploring_starts must be 0, got {short(self.exploring_starts)}")
        if self.seed + self.num_envs >= EVAL_SEED_BASE:
            raise ConfigError(f"training parameter 'seed' = {self.seed} would reach the evaluation seeds "
                              f"({EVAL_SEED_BASE:,})")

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
    def from_mapping(cls, values: Mapping[str, Any]) -> "TrainConfig":
        """The config of ``values``; a retired option at its no-op value (:data:`RETIRED`) is read without it."""
        values = without_retired(values)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f"unknown training parameter {unknown[0]!r} (value {short(values[unknown[0]])})")
        return cls(**values)

    @classmethod
    def load(cls, path: str | Path) -> "TrainConfig":
        return cls.from_mapping(node_parameters(path, TRAINER_NODE))


def linear(start: float, end: float, step: int, duration: int) -> float:
    fraction = min(max(step / duration, 0.0), 1.0)
    return start + (end - start) * fraction


#: Retired options: names this trainer does not have, each with the value at which it leaves the trainer's behaviour
#: as it is. A config, a run folder's config.yaml or a trainer state that sets one to that value is read without it;
#: any other value is refused. Tried and not kept: see docs/experiments.md. (``warmup_random`` is the Naive family's
#: random-action probability in guided missions, fixed at 0.2: uav_morl.references.demonstrator.NAIVE_RANDOM.)
RETIRED: dict[str, Any] = {
    "warmup_policy": "uniform", "warmup_random": 0.2, "guided_random_order": 0.0, "planned_data_end": 0.0,
    "behaviour_concentration": 1.0, "n_step": 1, "self_imitation_own_preference": False, "entropy_backup": True,
    "serving_points": False, "demonstration": 0.0, "demonstration_margin": 0.0, "guided_planned_random": 0.0}


def retired_no_op(key: str, value: Any) -> bool:
    """Whether ``key`` is a retired option and ``value`` the one that made it a no-op."""
    return (key in RETIRED and isinstance(value, bool) == isinstance(RETIRED[key], bool)
            and value == RETIRED[key])


def without_retired(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` less the retired options at their no-op values; :class:`ConfigError` for one at another value."""
    for key in sorted(set(values) & set(RETIRED)):
        if not retired_no_op(key, values[key]):
            raise ConfigError(f"training parameter {key!r} = {short(values[key])} is a retired option: the "
                              f"trainer runs as with {key} = {RETIRED[key]!r} (see docs/experiments.md)")
    return {k: v for k, v in values.items() if k not in RETIRED}


def as_run(saved: Mapping[str, Any]) -> dict[str, Any]:
    """A run's recorded config (its trainer state's, a snapshot's) as the trainer ran it: ``critic_layer_norm`` true
    with a set encoder, which configs could once say, left the set functions' critics without layer normalisation
    all the same, and reads as false."""
    values = dict(saved)
    if values.get("encoder", "mlp") != "mlp" and values.get("critic_layer_norm") is True:
        values["critic_layer_norm"] = False
    return values


def short(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters for error messages."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


class Rule(NamedTuple):
    """A value check of the validation table: what the value must be, and the test."""

    description: str
    holds: Callable[[Any], bool]


def _number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def _integer(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int)


POSITIVE_INT = Rule("a positive integer", lambda v: _integer(v) and v > 0)
NON_NEGATIVE_INT = Rule("a non-negative integer", lambda v: _integer(v) and v >= 0)
POSITIVE = Rule("a positive number", lambda v: _number(v) and v > 0)
NON_NEGATIVE = Rule("a non-negative number", lambda v: _number(v) and v >= 0)
FRACTION = Rule("a number in [0, 1]", lambda v: _number(v) and 0 <= v <= 1)
BOOL = Rule("true or false", lambda v: isinstance(v, bool))
TEXT = Rule("a string", lambda v: isinstance(v, str))
WIDTHS = Rule("a list of positive widths", lambda v: isinstance(v, list) and bool(v) and all(
    _integer(h) and h > 0 for h in v))


def one_of(*choices: str) -> Rule:
    return Rule(f"one of {', '.join(choices)}", lambda v: isinstance(v, str) and v in choices)


#: Every parameter's check, by key (the validation of :class:`TrainConfig`; cross-field rules in ``__post_init__``).
RULES: dict[str, Rule] = {
    # the agent (MosacHyperparameters)
    "hidden": WIDTHS, "gamma": FRACTION,            # γ = 1 is sound here: every mission ends within max_steps slots
    "critic_lr": POSITIVE, "actor_lr": POSITIVE, "alpha_lr": POSITIVE,
    "polyak": Rule("a number in (0, 1]", lambda v: _number(v) and 0 < v <= 1),
    "num_preferences": POSITIVE_INT, "initial_alpha": POSITIVE, "critic_layer_norm": BOOL,
    "device_order": one_of(*DEVICE_ORDERS), "encoder": one_of(*ENCODERS), "precision": one_of(*PRECISIONS), "compile_losses": BOOL,
    "self_imitation": NON_NEGATIVE, "self_imitation_critic": NON_NEGATIVE,
    "actor_average": Rule("a number in [0, 1)", lambda v: _number(v) and 0 <= v < 1),
    # the trainer
    "name": TEXT, "scenario": TEXT, "family": TEXT, "seed": NON_NEGATIVE_INT, "total_steps": POSITIVE_INT, "num_envs": POSITIVE_INT,
    "warmup_steps": NON_NEGATIVE_INT, "start_from": TEXT, "critic_warmup_updates": NON_NEGATIVE_INT,
    "exploring_starts": FRACTION, "guided_missions": FRACTION,
    "guided_planned": FRACTION, "self_imitation_source": one_of("all", "planned"),
    "updates_per_step": POSITIVE, "batch_size": POSITIVE_INT, "buffer_size": POSITIVE_INT,
    "entropy_start": FRACTION, "entropy_end": FRACTION, "entropy_decay_steps": POSITIVE_INT,
    "temperature_start": POSITIVE, "temperature_end": POSITIVE, "temperature_decay_steps": POSITIVE_INT,
    "eval_every": POSITIVE_INT, "eval_placements": POSITIVE_INT, "checkpoint_every": POSITIVE_INT,
    "threads": Rule("a positive integer or auto", lambda v: v == AUTO or POSITIVE_INT.holds(v)),
}
