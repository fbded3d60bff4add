"""How a training run computes: its matrix products' precision and its torch threads, ``auto`` chosen for this machine.

``precision: auto`` (the default) chooses ``bfloat16`` only where both hold:

* the CPU has bf16 units: the flag ``avx512_bf16`` or ``amx_bf16`` in ``/proc/cpuinfo`` (elsewhere than Linux:
  what torch reports, ``torch.cpu._is_avx512_bf16_supported`` / ``_is_amx_tile_supported``). A CPU without them
  emulates bf16 products and runs them 14–20× slower than float32;
* a probe confirms it (:func:`probe`, ≈ 1 s, run only where the flags are there): a few forward and backward passes
  of the agent's own networks at its update's rows (batch × J), float32 against bf16 autocast, on the run's
  threads; bf16 must take at most :data:`BF16_MARGIN` of float32's time — its arithmetic differs, so it has to
  pay clearly.

Otherwise ``float32``. ``threads: auto`` (the default) is the cores this process may run on,
``len(os.sched_getaffinity(0))``: every core of the machine, or those ``taskset`` leaves it. Two runs side by side on
one machine should not both take every core (each would slow the other down by more than it gains): give each
``--threads 1``, or pin each to its own cores (``taskset -c 0 uav-morl train …``, ``taskset -c 1 …``), which auto then
counts. Threads that wait for work sleep rather than spin: the ``uav-morl`` entry sets ``OMP_WAIT_POLICY=PASSIVE``
unless the environment sets it. With OpenMP's default (spinning), a two-thread update on a machine whose two cores
were shared with other work ran at 0.7–1.8 updates/s against 15–17 on one thread; with passive waiting two threads ran
at 16–18 (2026-12-17, the project's 2-core Xeon, load ≈ 6–10).

A run chooses once, at its start (:func:`resolve`, called by the trainer): the run folder's ``config.yaml``, its
checkpoints and its trainer state record the chosen values, and ``config.yaml`` names what was asked for and why in
its header. A resumed run keeps its start's choice (:func:`adopt`): ``auto`` in the config it is resumed with
matches whatever the run chose; an explicit value must equal it. This module holds no state: it reads the CPU's
flags when asked, and the driver sets the process's thread count (:func:`uav_morl.drivers.training.train`).
"""

import contextlib
import dataclasses
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, TypeVar

import torch

AUTO = "auto"
PRECISIONS = (AUTO, "float32", "bfloat16")
BF16_FLAGS = ("avx512_bf16", "amx_bf16")
BF16_MARGIN = 0.9
"""bf16 is chosen only if its probe takes at most this fraction of float32's time."""
PROBE_SECONDS = 2.0
"""The probe's budget: it stops timing once both precisions have had this long together (at least one pass each)."""
CPUINFO = Path("/proc/cpuinfo")
AUTO_KEYS = ("precision", "threads")
"""The parameters that may say ``auto``."""

Config = TypeVar("Config")


@dataclass(frozen=True)
class ProbeTimes:
    """Seconds of one forward + backward pass of the agent's networks, the fastest of the probe's passes."""

    float32_s: float
    bfloat16_s: float


@dataclass(frozen=True)
class Choice:
    """A resolved parameter: what was asked for, what was chosen, and why."""

    key: str
    requested: Any
    chosen: Any
    reason: str

    def note(self) -> str:
        return f"{self.key}: {self.chosen} (requested {self.requested}: {self.reason})"


# --- the CPU ------------------------------------------------------------------------------------------------------
def cpu_flags(cpuinfo: str | Path = CPUINFO) -> frozenset[str] | None:
    """The CPU's feature flags from ``cpuinfo`` (Linux), or None where there is no such file."""
    try:
        text = Path(cpuinfo).read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith("flags") and ":" in line:
            return frozenset(line.split(":", 1)[1].split())
    return frozenset()


def bf16_units(flags: frozenset[str] | None) -> list[str]:
    """The bf16 units named by ``flags`` (None: ask torch, where there is no /proc/cpuinfo)."""
    if flags is None:
        probes = {"avx512_bf16": "_is_avx512_bf16_supported", "amx_bf16": "_is_amx_tile_supported"}
        return [name for name, probe in probes.items() if getattr(torch.cpu, probe, lambda: False)()]
    return [name for name in BF16_FLAGS if name in flags]


def available_cores() -> int:
    """The cores this process may run on (its affinity mask; every CPU where the OS has no such call)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


# --- the probe ----------------------------------------------------------------------------------------------------
def probe(hp, obs_dim: int, num_actions: int, num_objectives: int, rows: int, threads: int | None = None,
          seconds: float = PROBE_SECONDS) -> ProbeTimes:
    """Time forward + backward passes of the agent's actor and twin critics (``hp``'s widths, layer norm and device
    order) on ``rows`` random rows, float32 and under bf16 autocast, alternately, on ``threads`` torch threads (the
    process's count is restored). One untimed pass of each first; then pairs of passes until ``seconds`` are spent
    (at most five pairs). Weights from a fixed generator; no global random state is drawn."""
    from uav_morl.learn.networks import Actor, TwinCritic

    init = torch.Generator().manual_seed(0)
    actor = Actor(obs_dim, num_objectives, num_actions, hp.hidden, hp.device_order, init, hp.encoder)
    critic = TwinCritic(obs_dim, num_objectives, num_actions, hp.hidden, hp.critic_layer_norm, hp.device_order, init,
                        hp.encoder)
    obs = torch.rand(rows, obs_dim, generator=init)
    w = torch.rand(rows, num_objectives, generator=init)
    contexts = {"float32": contextlib.nullcontext, "bfloat16": lambda: torch.autocast("cpu", dtype=torch.bfloat16)}

    def one_pass(precision: str) -> float:
        started = time.perf_counter()
        with contexts[precision]():
            loss = actor(obs, w).sum() + critic(obs, w).sum()
        loss.backward()
        return time.perf_counter() - started

    before = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        spent = sum(one_pass(p) for p in contexts)                               # warm-up: allocations, kernels
        best = {p: float("inf") for p in contexts}
        for _ in range(5):
            for p in contexts:
                took = one_pass(p)
                best[p], spent = min(best[p], took), spent + took
            if spent >= seconds:
                break
    finally:
        torch.set_num_threads(before)
    return ProbeTimes(best["float32"], best["bfloat16"])


# --- choosing -----------------------------------------------------------------------------------------------------
def choose_precision(requested: str, flags: frozenset[str] | None, timings: Callable[[], ProbeTimes]) -> Choice:
    """``requested`` if explicit; for ``auto``, bf16 where the CPU has bf16 units and ``timings()`` (run only then)
    shows bf16 at most :data:`BF16_MARGIN` of float32's time, else float32."""
    if requested != AUTO:
        return Choice("precision", requested, requested, "as configured")
    units = bf16_units(flags)
    if not units:
        return Choice("precision", AUTO, "float32", f"this CPU has no bf16 units (no {' or '.join(BF16_FLAGS)} "
                                                    f"flag); it would emulate bf16 products")
    t = timings()
    speed = f"probe: float32 {t.float32_s * 1e3:.1f} ms, bf16 {t.bfloat16_s * 1e3:.1f} ms per pass"
    if t.bfloat16_s <= BF16_MARGIN * t.float32_s:
        return Choice("precision", AUTO, "bfloat16", f"{', '.join(units)}; {speed}")
    return Choice("precision", AUTO, "float32", f"{', '.join(units)}, but bf16 is not faster here ({speed})")


def choose_threads(requested: int | str, cores: int | None = None) -> Choice:
    """``requested`` if a number; for ``auto``, the cores this process may use."""
    if requested != AUTO:
        return Choice("threads", requested, requested, "as configured")
    cores = available_cores() if cores is None else cores
    return Choice("threads", AUTO, cores, "the cores this process may use")


def resolve(config: Config, obs_dim: int, num_actions: int, num_objectives: int, cpuinfo: str | Path = CPUINFO,
            timings: Callable[[], ProbeTimes] | None = None) -> tuple[Config, list[Choice]]:
    """``config`` (a :class:`~uav_morl.learn.config.TrainConfig`) with ``threads`` and ``precision`` resolved, and the
    choices made (one per key that said ``auto``): the CPU's flags are read from ``cpuinfo``, and ``timings``
    replaces the probe (both for tests)."""
    choices = []
    threads = choose_threads(config.threads)
    if threads.requested == AUTO:
        choices.append(threads)
    if config.precision == AUTO:
        rows = config.batch_size * config.num_preferences
        timings = timings or (lambda: probe(config, obs_dim, num_actions, num_objectives, rows, threads.chosen))
        choices.append(choose_precision(AUTO, cpu_flags(cpuinfo), timings))
    resolved = dataclasses.replace(config, **{c.key: c.chosen for c in choices})
    return resolved, choices


def adopt(config: Config, saved: Mapping[str, Any]) -> Config:
    """``config`` for resuming a run whose recorded parameters are ``saved``: each of :data:`AUTO_KEYS` that says
    ``auto`` takes the run's recorded value (its start's choice); explicit values are left for the resume check."""
    kept = {k: saved[k] for k in AUTO_KEYS if getattr(config, k) == AUTO and saved.get(k, AUTO) != AUTO}
    return dataclasses.replace(config, **kept) if kept else config


def header(choices: list[Choice]) -> str:
    """Comment lines for a run's config.yaml: what ``auto`` became, and why."""
    return "".join(f"# {c.note()}\n" for c in choices)


def _main() -> int:
    """``python -m uav_morl.learn.arithmetic``: what auto chooses on this machine for the MOSAC-τ config."""
    from uav_morl.learn.config import TrainConfig
    from uav_morl.scenario import Scenario
    from uav_morl.sim.observation import observation_size
    from uav_morl.sim.uav import NUM_ACTIONS

    path = sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "params/train/mosac_tau.yaml"
    config = dataclasses.replace(TrainConfig.load(path), precision=AUTO, threads=AUTO)
    obs_dim = observation_size(Scenario.load().num_devices)
    print(f"bf16 units: {bf16_units(cpu_flags()) or 'none'}; torch sees {torch.backends.cpu.get_cpu_capability()}")
    _, choices = resolve(config, obs_dim, NUM_ACTIONS, 2)
    t = probe(config, obs_dim, NUM_ACTIONS, 2, config.batch_size * config.num_preferences)
    print(header(choices), end="")
    print(f"probe at {config.batch_size} × {config.num_preferences} rows: float32 {t.float32_s * 1e3:.1f} ms, bf16 "
          f"{t.bfloat16_s * 1e3:.1f} ms per forward + backward pass")
    return 0


if __name__ == "__main__":
    sys.exit(_main())
