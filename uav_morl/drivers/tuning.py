"""Trials on Ray Tune: each :class:`~uav_morl.drivers.trials.TrialSpec` is a trial of one function trainable.

* Every evaluation is a ``tune.report`` with a checkpoint (the trial's training state); an interrupted experiment
  (Ctrl-C, a killed driver, a lost node) continues with :func:`run_trials` ``(…, restore=True)``, which calls
  ``Tuner.restore`` on the same folder: finished trials stay finished, the others resume from their last
  checkpoint, errored ones are tried again.
* ``address``: a running Ray cluster (``host:port``, or ``ray://host:port`` for Ray Client); it is probed first,
  and one that does not answer is a one-line error within the probe's timeout, with nothing started. Without it
  Ray starts on this machine. Ray 2.61's own servers (GCS, raylet, workers) listen on every interface, whatever
  node address they are given (``ss -ltnp``), behind Ray's token authentication: docs/robustness.md says more.
  On a cluster ``out`` must be storage every node sees (NFS, or an ``s3://`` URI).
* A trial asks for ``threads`` CPUs; at most ``cores // threads`` run at once unless ``concurrency`` says otherwise
  (``cores``: those this process may use, so ``taskset -c 0`` runs one trial at a time); a local Ray is given only
  the CPUs of that many trials, which holds for a restored experiment too.
* A trial that raises is reported by name with the last line of its error; the others run to their end.
"""

import dataclasses
import json
import os
import socket
from pathlib import Path
from typing import Any, Callable
from urllib.parse import urlparse

from uav_morl import UserError
from uav_morl.drivers.trials import TrialSpec, run_trial
from uav_morl.learn.arithmetic import available_cores

EXPERIMENT = "trials"
RERUNS = "reruns"
"""A comparison's reruns: ``out/reruns/<n>/`` each holds an experiment of its own (:func:`read_comparison`)."""
PROBE_TIMEOUT_S = 10.0
OBJECT_STORE_BYTES = 256 * 1024 ** 2


class ClusterError(UserError, ConnectionError):
    """A Ray cluster address that cannot be reached."""


class ExperimentStopped(RuntimeError):
    """Tune gave the experiment up (a worker killed by Ray's memory monitor, a lost node): what the trials had
    checkpointed stays, and ``restore`` continues from there."""


def trainable(config: dict[str, Any]) -> None:
    """The function trainable: ``config["trial"]`` is a :class:`TrialSpec` as a dict."""
    import shutil
    import tempfile

    from ray import tune

    spec = TrialSpec(**config["trial"])
    checkpoint = tune.get_checkpoint()

    def report(row: dict[str, Any], folder: Path | None) -> None:
        tune.report(row, checkpoint=None if folder is None else tune.Checkpoint.from_directory(str(folder)))

    if checkpoint is None:
        run_trial(spec, report)
        return
    with checkpoint.as_directory() as restored, tempfile.TemporaryDirectory() as copy:
        # a private copy: the trial's next checkpoints must not write into the one it came from
        shutil.copytree(restored, copy, dirs_exist_ok=True)
        run_trial(spec, report, restore=Path(copy))


def probe(address: str, timeout: float = PROBE_TIMEOUT_S) -> None:
    """Raise :class:`ClusterError` unless something listens at ``address`` (``host:port`` or ``ray://host:port``)."""
    parsed = urlparse(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parsed.hostname, parsed.port
    except ValueError:
        host, port = None, None
    if not host or not port:
        raise ClusterError(f"--address must be host:port or ray://host:port, got {address[:80]!r}")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as err:
        raise ClusterError(f"no Ray cluster answers at {address[:80]} ({type(err).__name__}: "
                           f"{' '.join(str(err).split())[:80]}); nothing was started") from None


def start_ray(address: str | None, cpus: int | None = None) -> None:
    """Ray on this machine with ``cpus`` CPUs (default: the cores this process may use), or a cluster's."""
    import ray

    if ray.is_initialized():
        return
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    # a snapshot of the experiment at every checkpoint is what makes restore lose nothing; Tune's warning about it
    # would print at every evaluation
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    if address is None:
        # trials exchange only their specs and rows through Ray (checkpoints go through the file system): a small
        # object store, which fits a container's small /dev/shm
        ray.init(num_cpus=cpus or available_cores(), include_dashboard=False, log_to_driver=False,
                 configure_logging=False, object_store_memory=OBJECT_STORE_BYTES)
    else:
        probe(address)
        ray.init(address=address, log_to_driver=False, configure_logging=False)


def run_trials(specs: list[TrialSpec], out: str | Path, address: str | None = None, concurrency: int | None = None,
               restore: bool = False, log: Callable[[str], Any] = print, verbose: int = 0):
    """Run (or, with ``restore``, continue) the trials; returns Tune's ``ResultGrid`` (:func:`read_trials` reads
    what they reported)."""
    from ray import tune

    storage = Path(out).resolve()
    experiment = storage / EXPERIMENT
    threads = max(spec.threads for spec in specs)
    if concurrency is None:
        concurrency = max(1, available_cores() // threads)
    # a local Ray gets the CPUs of `concurrency` trials and no more: a restored experiment keeps no concurrency
    # limit of its own (a trial tried again beside the next one would share a core, and equal wall-clock with it)
    start_ray(address, cpus=concurrency * threads)
    runnable = tune.with_resources(trainable, {"cpu": threads})
    if restore:
        if not tune.Tuner.can_restore(str(experiment)):
            raise UserError(f"{experiment}: no Tune experiment to restore there")
        tuner = tune.Tuner.restore(str(experiment), trainable=runnable, resume_unfinished=True, resume_errored=True)
        log(f"restoring {experiment}")
    else:
        tuner = tune.Tuner(
            runnable,
            param_space={"trial": tune.grid_search([spec.as_dict() for spec in specs])},
            tune_config=tune.TuneConfig(max_concurrent_trials=concurrency, reuse_actors=False),
            run_config=tune.RunConfig(
                name=EXPERIMENT, storage_path=str(storage), verbose=verbose,
                failure_config=tune.FailureConfig(max_failures=0, fail_fast=False),
                checkpoint_config=tune.CheckpointConfig(num_to_keep=2)))
        log(f"{len(specs)} trial(s), at most {concurrency} at once, {threads} CPU(s) each → {experiment}")
    try:
        return tuner.fit()
    except RuntimeError as err:                     # Tune's "Caught unexpected exception: ..." ends the experiment
        reason = " ".join(str(err).split())
        raise ExperimentStopped(f"Ray stopped the experiment in {experiment}: {reason[:300]}; what its trials "
                                f"checkpointed stays: continue it with --restore") from err


ROW_KEYS = ("step", "train_s", "updates", "front")
"""What a trial's row keeps of a Tune result besides its ``greedy_*`` indicators."""


@dataclasses.dataclass
class TrialRecord:
    """What a trial's folder says: its spec, the rows it reported (each step once, in order) and its state:
    ``finished`` (its budget spent), ``failed`` (with the last line of its error) or ``unfinished``."""

    spec: TrialSpec
    rows: list[dict[str, Any]]
    state: str
    error: str = ""


def read_trials(out: str | Path) -> list[TrialRecord]:
    """The trials of the experiment in ``out``, read from their folders (no Ray needed), in the order of their
    specs. A trial's rows come from its ``result.json`` (one object a report; a restored trial reports again from
    its checkpoint's step, and the later row of a step replaces the earlier one)."""
    records = []
    for folder in sorted(Path(out, EXPERIMENT).glob("*/params.json")):
        trial_dir = folder.parent
        spec = TrialSpec(**json.loads(folder.read_text())["trial"])
        by_step: dict[int, dict[str, Any]] = {}
        results = trial_dir / "result.json"
        if results.exists():
            for line in results.read_text().splitlines():
                record = json.loads(line) if line.strip() else {}
                if "step" in record:
                    by_step[int(record["step"])] = {k: v for k, v in record.items() if k in ROW_KEYS
                                                    or k.startswith("greedy_")}
        rows = [row for _, row in sorted(by_step.items())]
        done = bool(rows) and spec.pacing().spent(rows[-1]["step"], rows[-1]["train_s"])
        error_file = trial_dir / "error.txt"
        if done:
            records.append(TrialRecord(spec, rows, "finished"))
        elif error_file.exists():
            lines = [line for line in error_file.read_text(errors="replace").splitlines() if line.strip()]
            records.append(TrialRecord(spec, rows, "failed", lines[-1][:300] if lines else "an error"))
        else:
            records.append(TrialRecord(spec, rows, "unfinished"))
    return records


def experiments(out: str | Path) -> list[Path]:
    """The folders of a comparison's experiments, in the order they were started: ``out`` itself, then each
    rerun under ``out/reruns/``."""
    reruns = sorted((p for p in Path(out, RERUNS).glob("*") if p.name.isdigit() and (p / EXPERIMENT).is_dir()),
                    key=lambda p: int(p.name))
    return [Path(out), *reruns]


def read_comparison(out: str | Path) -> tuple[list[TrialRecord], list[TrialRecord]]:
    """The trials of a comparison and the ones a rerun replaced: a trial (learner, seed) run again in a later
    experiment of ``out`` (:func:`experiments`) counts as that run, whatever its state, and the earlier run is
    kept on disk and returned second."""
    current: dict[str, TrialRecord] = {}
    replaced: list[TrialRecord] = []
    for folder in experiments(out):
        for record in read_trials(folder):
            if record.spec.name in current:
                replaced.append(current[record.spec.name])
            current[record.spec.name] = record
    return list(current.values()), replaced
