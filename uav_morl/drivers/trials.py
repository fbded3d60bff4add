"""One trial of a comparison or a sweep: one learner, one config, one seed, trained and evaluated, resumable.

A :class:`TrialSpec` is plain data (it travels to a Ray worker as a dict). :func:`run_trial` trains it in its run
folder and hands every evaluation to ``report(row, checkpoint_dir)``, with a folder holding the trial's whole
training state at that point; given such a folder back (``restore``), it continues from there:

* **MOSAC** (any config of ``params/train/`` or a config file): the trainer's state (:meth:`Trainer.state_dict`):
  a restored run continues bit for bit as if never stopped. Its schedules (warm-up, τ and target-entropy decay)
  are scaled to the trial's step budget as :func:`budget_config` says.
* **Envelope, GPI-LS** (morl-baselines 1.3.0 at its defaults): networks, optimizer, replay buffer, counters and
  generators (:mod:`uav_morl.references.baseline_state`); the library's ``train()`` is entered again on restore.

The rows carry ``step``, ``train_s`` (training wall-clock, evaluations left out), ``updates`` and the greedy
indicators, and the greedy front of that evaluation (``front``: preferences, returns, data, battery, arrived): the
last row's is the trial's final front, from which the comparison's table and Fig. 2 are built.
"""

import dataclasses
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from uav_morl.evaluation.fronts import FrontReport, indicators
from uav_morl.evaluation.pacing import Pacing
from uav_morl.learn.config import TrainConfig
from uav_morl.references.baselines import ALGORITHMS as BASELINES

PAPER_STEPS = 500_000
CHECKPOINT_FILE = {"mosac": "trainer_state.pt", "baseline": "baseline_state.pt"}

Report = Callable[[dict[str, Any], Path | None], None]


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """``learner``: the name in tables (``mosac-tau-paper``, ``envelope``, …); ``config_file``: a MOSAC config
    (``None`` for a baseline). Budget and cadence as :class:`~uav_morl.evaluation.pacing.Pacing`."""

    learner: str
    seed: int
    steps: int
    placements: int
    scenario_file: str
    runs_dir: str
    config_file: str | None = None
    eval_every: int | None = None
    seconds: float | None = None
    eval_seconds: float | None = None
    threads: int = 1

    @property
    def name(self) -> str:
        return f"{self.learner} seed {self.seed}"

    @property
    def run_dir(self) -> Path:
        return Path(self.runs_dir) / self.learner / f"seed{self.seed}"

    def pacing(self) -> Pacing:
        return Pacing(self.steps, eval_every=self.eval_every, seconds=self.seconds, eval_seconds=self.eval_seconds)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def budget_config(config: TrainConfig, steps: int, seed: int, eval_every: int, placements: int) -> TrainConfig:
    """A config run at another budget: schedules scaled by steps / 500K (the paper's are set for 500K),
    evaluation as asked."""
    scale = min(1.0, steps / PAPER_STEPS)
    scaled = lambda n: max(1, int(round(n * scale)))                      # noqa: E731
    return dataclasses.replace(
        config, total_steps=steps, seed=seed, eval_every=eval_every, eval_placements=placements,
        checkpoint_every=steps, warmup_steps=min(scaled(config.warmup_steps), steps // 2),
        buffer_size=min(config.buffer_size, max(steps, 1)),
        entropy_decay_steps=scaled(config.entropy_decay_steps),
        temperature_decay_steps=scaled(config.temperature_decay_steps))


def front_record(report: FrontReport) -> dict[str, list]:
    """A front as plain lists (a trial's result); :func:`front_from_record` reads it back."""
    return {"name": report.name, "weights": np.asarray(report.weights).tolist(),
            "returns": np.asarray(report.returns).tolist(), "data": np.asarray(report.data).tolist(),
            "battery": np.asarray(report.battery).tolist(), "arrived": np.asarray(report.arrived).tolist()}


def front_from_record(record: dict[str, list]) -> FrontReport:
    weights, returns = np.asarray(record["weights"], float), np.asarray(record["returns"], float)
    return FrontReport(record["name"], weights, returns, np.asarray(record["data"], float),
                       np.asarray(record["battery"], float), np.asarray(record["arrived"], float),
                       indicators(returns, weights))


def run_trial(spec: TrialSpec, report: Report, restore: Path | None = None, log: Callable[[str], Any] = print,
              show_progress: bool = False) -> dict[str, Any]:
    """Train ``spec`` (from ``restore``, a folder ``report`` was handed, when given); returns the last row."""
    import torch

    from uav_morl.scenario import Scenario
    from uav_morl.sim.world import world_for

    torch.set_num_threads(spec.threads)
    scenario = Scenario.load(spec.scenario_file)
    world = world_for(scenario)
    spec.run_dir.mkdir(parents=True, exist_ok=True)
    if spec.config_file is not None:
        return _run_mosac(spec, scenario, world, report, restore, show_progress)
    if spec.learner not in BASELINES:
        raise ValueError(f"trial {spec.name}: unknown learner {spec.learner!r} (a MOSAC trial names its config_file; "
                         f"the baselines are {', '.join(BASELINES)})")
    return _run_baseline(spec, world, report, restore, log, show_progress)


def _checkpoint(write: Callable[[Path], None], name: str) -> Path:
    folder = Path(tempfile.mkdtemp(prefix="uav_morl_trial_"))
    write(folder / name)
    return folder


def _report_and_clean(report: Report, row: dict[str, Any], folder: Path | None) -> None:
    try:
        report(row, folder)
    finally:
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)


def _run_mosac(spec: TrialSpec, scenario, world, report: Report, restore: Path | None,
               show_progress: bool) -> dict[str, Any]:
    from uav_morl.drivers.training import trainer_for
    from uav_morl.learn import checkpoint

    config = budget_config(TrainConfig.load(spec.config_file), spec.steps, spec.seed,
                           spec.eval_every or spec.steps, spec.placements)
    config = dataclasses.replace(config, threads=spec.threads)
    trainer = trainer_for(config, scenario, spec.run_dir, resume=False, world=world)
    if restore is not None:
        trainer.load_state_dict(checkpoint.load(restore / CHECKPOINT_FILE["mosac"]))   # its metrics files trimmed
    last: dict[str, Any] = {}

    def evaluated(row: dict[str, Any]) -> None:
        nonlocal last
        front = dataclasses.replace(trainer.last_reports["greedy"], name=config.name)
        last = {**trial_row(row, row["train_s"]), "front": front_record(front)}
        folder = _checkpoint(lambda path: checkpoint.save(path, trainer.state_dict()), CHECKPOINT_FILE["mosac"])
        _report_and_clean(report, last, folder)

    trainer.run(show_progress=show_progress, pacing=spec.pacing(), on_evaluation=evaluated)   # total_steps = steps
    return last


def _run_baseline(spec: TrialSpec, world, report: Report, restore: Path | None, log,
                  show_progress: bool) -> dict[str, Any]:
    from uav_morl.references.baselines import train_baseline

    last: dict[str, Any] = {}

    def evaluated(row: dict[str, Any], save: Callable[[Path], None], front: FrontReport) -> None:
        nonlocal last
        last = {**trial_row(row, row["wall_s"]), "front": front_record(front)}
        _report_and_clean(report, last, _checkpoint(save, CHECKPOINT_FILE["baseline"]))

    train_baseline(spec.learner, world, spec.steps, spec.seed, spec.eval_every, spec.placements, spec.run_dir,
                   log=log, show_progress=show_progress, seconds=spec.seconds, eval_seconds=spec.eval_seconds,
                   resume_from=None if restore is None else restore / CHECKPOINT_FILE["baseline"],
                   on_evaluation=evaluated)
    return last


def trial_row(row: dict[str, Any], train_s: float) -> dict[str, Any]:
    """The columns every learner reports, under one set of names."""
    return {"step": int(row["step"]), "train_s": float(train_s), "updates": row.get("updates"),
            **{k: float(row[k]) for k in row if k.startswith("greedy_") and isinstance(row[k], (int, float))}}
