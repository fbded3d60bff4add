"""``uav-morl average``: one policy from a window of a run's snapshots, by averaging their actors' weights.

A run trained with ``--snapshots`` keeps the deployed policy of every evaluation (the Polyak-averaged actor,
``actor_average``, which spans ≈ 10K updates). After the schedules have decayed (the entropy target by 250K steps,
τ by 100K), the data share at w = (1, 0) of consecutive snapshots still scatters by ±2–3 points on 20 placements
while its mean over hundreds of thousands of steps barely moves (README, "Where the learner stands"). The uniform
average of the snapshots' weights over such a window (stochastic weight averaging, Izmailov et al. 2018) is one
policy that sits in the middle of that scatter instead of at a point of it chosen by a noisy evaluation.

Every snapshot in the window must come from the same run: the same scenario, observation layout, networks and
training config (a run extended with ``--total-steps`` counts as one run). The result is a policy checkpoint
(``meta`` + ``actor``; no critics — they were never averaged) that ``evaluate``, the demo and the policy server load
like any other; its ``meta["averaged"]`` records the window and the snapshots' steps.
"""

from pathlib import Path
from typing import Any

import torch

from uav_morl.learn import checkpoint
from uav_morl.learn.trainer import snapshot_paths, snapshot_step

# meta entries that legitimately differ between snapshots of one run
_PER_SNAPSHOT = {"step"}
_PER_EXTENSION = {"total_steps"}


def window(run: str | Path, first_step: int, last_step: int | None = None) -> list[Path]:
    """The run's snapshots with ``first_step ≤ step ≤ last_step`` (no upper bound if None), in step order."""
    if last_step is not None and last_step < first_step:
        raise ValueError(f"average: the window's last step {last_step:,} is before its first step {first_step:,}")
    found = snapshot_paths(run)
    if not found:
        raise ValueError(f"average: {run} has no snapshots (train it with --snapshots)")
    chosen = [p for p in found if snapshot_step(p) >= first_step
              and (last_step is None or snapshot_step(p) <= last_step)]
    if not chosen:
        steps = [snapshot_step(p) for p in found]
        raise ValueError(f"average: {run} has no snapshot between steps {first_step:,} and "
                         f"{'the end' if last_step is None else f'{last_step:,}'} (its snapshots span "
                         f"{min(steps):,}–{max(steps):,})")
    return chosen


# what a policy reads when a checkpoint has no such entry (MosacPolicy.load)
_META_DEFAULTS = {"device_order": "fixed"}


def _comparable(meta: dict[str, Any]) -> dict[str, Any]:
    """The entries that make snapshots one run's. An option a snapshot does not name counts at its default, and one
    of the trainer's retired options at its no-op value (:data:`uav_morl.learn.config.RETIRED`) counts as absent,
    and the config reads as it ran (:func:`uav_morl.learn.config.as_run`): a run whose snapshots were written by
    trainers with different sets of options compares as one run."""
    from uav_morl.learn.config import TrainConfig, as_run, retired_no_op
    out = {**_META_DEFAULTS, **{k: v for k, v in meta.items() if k not in _PER_SNAPSHOT and not retired_no_op(k, v)}}
    if isinstance(out.get("config"), dict):
        config = {**TrainConfig().parameters(),
                  **{k: v for k, v in as_run(out["config"]).items() if not retired_no_op(k, v)}}
        out["config"] = {k: v for k, v in config.items() if k not in _PER_EXTENSION}
    return out


def average_snapshots(paths: list[Path]) -> dict[str, Any]:
    """The policy checkpoint whose actor is the uniform average of the snapshots' actors."""
    if not paths:
        raise ValueError("average: no snapshots to average")
    payloads = [checkpoint.load(p) for p in paths]
    reference = _comparable(payloads[0]["meta"])
    for path, payload in zip(paths[1:], payloads[1:]):
        other = _comparable(payload["meta"])
        if other != reference:
            differ = sorted(k for k in set(reference) | set(other) if reference.get(k) != other.get(k))
            if "config" in differ:
                a, b = reference.get("config", {}), other.get("config", {})
                differ += [f"config.{k}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
            raise ValueError(f"average: {path} is not a snapshot of the same run as {paths[0]} "
                             f"(differs in: {', '.join(differ)})")
    actor = {}
    for name, first in payloads[0]["actor"].items():
        values = [p["actor"][name] for p in payloads]
        if first.is_floating_point():
            actor[name] = torch.stack([v.double() for v in values]).mean(dim=0).to(first.dtype)
        else:                                  # integer buffers (none today) must agree, not be averaged
            if any(not torch.equal(v, first) for v in values[1:]):
                raise ValueError(f"average: the snapshots' actors differ in the non-float entry {name!r}")
            actor[name] = first.clone()
    steps = [int(p["meta"]["step"]) for p in payloads]
    meta = dict(payloads[-1]["meta"], step=steps[-1],
                averaged={"snapshots": len(paths), "first_step": steps[0], "last_step": steps[-1], "steps": steps})
    return {"meta": meta, "actor": actor}


def average_run(run: str | Path, out: str | Path, first_step: int, last_step: int | None = None) -> dict[str, Any]:
    """Average ``run``'s snapshots in the window and write the policy to ``out``; returns the checkpoint."""
    payload = average_snapshots(window(run, first_step, last_step))
    checkpoint.save(out, payload)
    return payload
