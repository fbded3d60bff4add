"""Training runs: the trainer with the demonstrator its config asks for, and the process settings a run takes.

The learner (:mod:`uav_morl.learn`) does not know how guided missions are flown, and the references
(:mod:`uav_morl.references`) do not know the learner; this driver knows both. :func:`demonstrator_for` builds the
planner-tour demonstrator of a config, :func:`trainer_for` a trainer with it (resumed from the run folder when it
holds a run), and :func:`train` runs one, online or from bags, on the config's number of torch threads.
"""

import contextlib
import signal
import threading
from pathlib import Path
from typing import Callable

import torch

from uav_morl.learn.config import TrainConfig
from uav_morl.learn.trainer import Trainer, resume_or_start
from uav_morl.references.demonstrator import FamilyTours, PlannedTours
from uav_morl.scenario import Scenario
from uav_morl.sim.family import Family
from uav_morl.sim.world import World, world_for


def demonstrator_for(config: TrainConfig, world: World) -> PlannedTours:
    """The demonstrator of ``config``'s guided missions: the planner's tours for a share ``guided_planned`` of them,
    the Naive family for the rest."""
    return PlannedTours(world, config.num_envs, planned=config.guided_planned)


def trainer_for(config: TrainConfig, scenario: Scenario, out: str | Path, resume: bool = True,
                snapshots: bool = False, world: World | None = None, family: Family | None = None,
                start_from: str | Path | None = None) -> Trainer:
    """A trainer for ``config`` writing to ``out``, with its demonstrator (a family's: :class:`FamilyTours`); with
    ``resume``, continued from the ``trainer_state.pt`` in ``out`` if there is one."""
    world = world if world is not None else world_for(scenario)
    if family is None:
        demonstrator = demonstrator_for(config, world)
    else:                                            # a family's guided missions, each in its own scenario
        demonstrator = (FamilyTours(family, config.num_envs, planned=config.guided_planned)
                        if config.guided_missions > 0 else None)
    return resume_or_start(config, scenario, out, demonstrator, resume=resume, snapshots=snapshots, world=world,
                           family=family, start_from=start_from)


def train(config: TrainConfig, scenario: Scenario, out: str | Path, resume: bool = True, snapshots: bool = False,
          bags: str | Path | None = None, show_progress: bool = True, log: Callable[[str], object] = print,
          family: Family | None = None, start_from: str | Path | None = None) -> Trainer:
    """Train ``config`` into the run folder ``out`` on ``config.threads`` torch threads (set for this process).

    Online it resumes a run found in ``out`` (unless ``resume`` is false); with ``bags`` (a bag or a folder of
    them) it trains offline from their transitions (:mod:`uav_morl.learn.offline`), always from the start.
    ``start_from`` is the file the config's ``start_from`` names, resolved (a new run starts from its actor).
    ``auto`` precision and threads are resolved by the trainer (:mod:`uav_morl.learn.arithmetic`; a resumed run
    keeps its start's choice) and logged."""
    if bags is not None:
        from uav_morl.learn.offline import OfflineTrainer
        trainer = OfflineTrainer(config, scenario, out, bags, log=log, snapshots=snapshots)
    else:
        trainer = trainer_for(config, scenario, out, resume=resume, snapshots=snapshots, family=family,
                              start_from=start_from)
        if trainer.progress.step:
            log(f"resuming {out} at step {trainer.progress.step:,}")
    for choice in trainer.choices:
        log(choice.note())
    torch.set_num_threads(trainer.cfg.threads)
    with stop_on_signals() as asked:
        trainer.run(show_progress=show_progress, stop=asked)
    if asked() and trainer.progress.step < trainer.cfg.total_steps:      # stopped before its end
        log(f"stopped at step {trainer.progress.step:,}; its state is saved in {out}")
        raise KeyboardInterrupt
    return trainer


@contextlib.contextmanager
def stop_on_signals():
    """While a run trains: the first Ctrl-C (SIGINT) or SIGTERM asks it to stop after the step it is in, where it
    saves its state (nothing since the last checkpoint is lost); a second one acts at once, as without this. Yields
    the question the run asks after every step. A signal the process ignores (SIGINT of a job started with ``&``)
    stays ignored; off the main thread (where no handler can be set) it never asks."""
    asked = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield asked.is_set
        return
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    before = {s: handler for s, handler in before.items() if handler is not signal.SIG_IGN}   # ignored: stays so

    def ask(signum, frame):
        asked.set()
        for s, handler in before.items():
            signal.signal(s, handler)

    for s in before:
        signal.signal(s, ask)
    try:
        yield asked.is_set
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)
