"""When a training run is evaluated and when it ends: by environment steps, or by training wall-clock.

A comparison at equal wall-clock gives every learner the same seconds of training (evaluations left out) and
evaluates each every so many of those seconds, whatever its throughput; a comparison at equal steps gives each the
same steps. :class:`Pacing` says which, for MOSAC's trainer and for the baselines alike.
"""

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class Pacing:
    """``steps``: the most environment steps a run takes. ``seconds``: the most seconds of training wall-clock
    (evaluation time left out); ``None``, no limit. A run is evaluated every ``eval_every`` steps, or every
    ``eval_seconds`` seconds of training wall-clock when that is given, and once more where it ends."""

    steps: int
    eval_every: int | None = None
    seconds: float | None = None
    eval_seconds: float | None = None

    def __post_init__(self):
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or self.steps <= 0:
            raise ValueError(f"pacing: steps must be a positive integer, got {self.steps!r}")
        if self.eval_every is None and self.eval_seconds is None:
            raise ValueError("pacing: give eval_every (steps) or eval_seconds")
        if self.eval_every is not None and (isinstance(self.eval_every, bool) or not isinstance(self.eval_every, int)
                                            or self.eval_every <= 0):
            raise ValueError(f"pacing: eval_every must be a positive integer, got {self.eval_every!r}")
        for name in ("seconds", "eval_seconds"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and not isinstance(value, bool)
                                          and math.isfinite(value) and value > 0):
                raise ValueError(f"pacing: {name} must be a positive number of seconds, got {value!r}")

    def due(self, step: int, train_s: float, last_step: int, last_train_s: float) -> bool:
        """Whether a run at ``step`` after ``train_s`` seconds of training, last evaluated at ``last_step`` /
        ``last_train_s``, is evaluated now (its end is evaluated by the caller)."""
        if self.eval_seconds is not None:
            return train_s - last_train_s >= self.eval_seconds
        return step // self.eval_every > last_step // self.eval_every

    def spent(self, step: int, train_s: float) -> bool:
        """Whether the run has used its budget."""
        return step >= self.steps or (self.seconds is not None and train_s >= self.seconds)

    def describe(self) -> str:
        budget = f"{self.steps:,} steps" + (f" or {self.seconds:g} s of training" if self.seconds else "")
        cadence = f"every {self.eval_seconds:g} s" if self.eval_seconds else f"every {self.eval_every:,} steps"
        return f"{budget}, evaluated {cadence}"
