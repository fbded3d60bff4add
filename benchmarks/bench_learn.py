"""Learner throughput on CPU: MOSAC updates/s and env-steps/s, against baselines measured in the same process.

    python benchmarks/bench_learn.py [--seconds 6] [--batch 256] [--envelope] [--ceiling] [--only PART ...]

What is measured (one process, the same replay data collected from Harvest-v0 with random valid actions):

* ``naive torch``: the textbook layout of discrete SAC extended to MOSAC — two critic MLPs and two target MLPs
  as separate modules, default (per-tensor) Adam, the actor's loss recomputing both critics after their step.
* ``uav_morl``: the project's :class:`~uav_morl.learn.mosac.Mosac` — the twin critics as one stacked module
  (``bmm``), fused Adam, one Polyak ``lerp`` over three tensors, the critics' forward pass shared by the
  critic and actor losses, one backward pass of the three losses' sum; with 1 and 2 threads.
* ``bf16 products``: the same with ``precision: bfloat16`` (the networks' matrix products under bf16 autocast;
  pays only where the CPU has AMX or AVX-512 BF16 — the first line says whether it has); and each of float32 and
  bf16 with ``compile_losses`` (the forward passes and losses as one ``torch.compile`` graph);
* ``paper protocol`` loop: act with π^τ on one scenario, step it, store, one update — env-steps/s = updates/s,
  in float32 and with bf16 products, each eager and with compiled losses.
* ``shipped config`` loop: params/train/mosac_tau.yaml (16 scenarios, batch 128, 0.5 update per env step), with
  its ``auto`` precision and threads resolved as a training run resolves them (the line says what they became).

``--only updates paper shipped`` times some of the parts (Envelope, with ``--envelope``, is timed whichever).
* ``Envelope`` (``--envelope``, needs morl-baselines: ``scripts/bootstrap.sh baselines``): morl-baselines 1.3.0's
  Envelope at its defaults (4 × 256 MLP, batch 256, 4 sampled weights, prioritised replay) on the same env,
  ``update()`` timed after filling its buffer with the same transitions, first and last in the run; the faster
  of the two is the baseline.

Each figure is the median of three timed windows. Ratios are against ``naive torch`` (and against Envelope).
"""

import argparse
import copy
import dataclasses
import os
import statistics
import sys
import time
from pathlib import Path

# as the uav-morl entry does, before torch loads OpenMP: idle threads sleep (uav_morl.learn.arithmetic says why)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from torch import nn  # noqa: E402

from uav_morl.drivers.training import trainer_for  # noqa: E402
from uav_morl.learn.arithmetic import bf16_units, cpu_flags  # noqa: E402
from uav_morl.learn.config import TrainConfig  # noqa: E402
from uav_morl.learn.mosac import (Mosac, MosacHyperparameters, actor_loss, alpha_loss, critic_loss,  # noqa: E402
                                  masked_policy, sample_preferences, soft_target, target_entropy)
from uav_morl.learn.networks import mlp  # noqa: E402
from uav_morl.learn.replay import ReplayBuffer  # noqa: E402
from uav_morl.scenario import Scenario  # noqa: E402
from uav_morl.sim.batch import HarvestBatch  # noqa: E402
from uav_morl.sim.world import world_for  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PARTS = ("updates", "paper", "shipped")


class NaiveMosac:
    """MOSAC written the straightforward way (the reference the project's layout is measured against)."""

    def __init__(self, obs_dim: int, num_actions: int, hp: MosacHyperparameters):
        self.hp, m, a = hp, 2, num_actions
        self.actor = mlp(obs_dim + m, hp.hidden, a)
        self.q1, self.q2 = mlp(obs_dim + m, hp.hidden, m * a), mlp(obs_dim + m, hp.hidden, m * a)
        self.t1, self.t2 = copy.deepcopy(self.q1), copy.deepcopy(self.q2)
        self.log_alpha = torch.zeros((), requires_grad=True)
        self.q_opt = torch.optim.Adam(list(self.q1.parameters()) + list(self.q2.parameters()), lr=hp.critic_lr,
                                      foreach=False)
        self.pi_opt = torch.optim.Adam(self.actor.parameters(), lr=hp.actor_lr, foreach=False)
        self.a_opt = torch.optim.Adam([self.log_alpha], lr=hp.alpha_lr, foreach=False)
        self.g = torch.Generator().manual_seed(0)
        self.m, self.a = m, a

    def _q(self, n1, n2, x):
        return torch.stack([n1(x), n2(x)]).view(2, x.shape[0], self.m, self.a)

    def update(self, batch, entropy_fraction):
        obs, action, reward, next_obs, not_done, mask, next_mask = batch[:7]
        j = self.hp.num_preferences
        w = sample_preferences(obs.shape[0] * j, self.m, self.g)
        obs, action, reward, next_obs, not_done, mask, next_mask = (
            t.repeat_interleave(j, 0) for t in (obs, action, reward, next_obs, not_done, mask, next_mask))
        x, nx = torch.cat([obs, w], 1), torch.cat([next_obs, w], 1)
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            npi, nlogpi = masked_policy(self.actor(nx), next_mask)
            y = soft_target(reward, not_done, npi, nlogpi, self._q(self.t1, self.t2, nx), w, alpha, self.hp.gamma)
        loss = critic_loss(self._q(self.q1, self.q2, x), action, y)
        self.q_opt.zero_grad()
        loss.backward()
        self.q_opt.step()
        pi, logpi = masked_policy(self.actor(x), mask)
        with torch.no_grad():
            q = self._q(self.q1, self.q2, x)
        loss_pi = actor_loss(pi, logpi, q, w, alpha)
        self.pi_opt.zero_grad()
        loss_pi.backward()
        self.pi_opt.step()
        loss_a = alpha_loss(pi.detach(), logpi.detach(), self.log_alpha, target_entropy(mask, entropy_fraction))
        self.a_opt.zero_grad()
        loss_a.backward()
        self.a_opt.step()
        with torch.no_grad():
            for net, target in ((self.q1, self.t1), (self.q2, self.t2)):
                for p, tp in zip(net.parameters(), target.parameters()):
                    tp.mul_(1 - self.hp.polyak).add_(p, alpha=self.hp.polyak)


def collect(world, steps: int, seed: int = 0) -> list[tuple]:
    """Transitions of random valid actions from the batched simulator (shared by every contender)."""
    batch = HarvestBatch(16, world=world)
    obs, info = batch.reset(seed=seed)
    mask = info["action_mask"]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps // 16):
        actions = (rng.random(mask.shape) * mask).argmax(1)
        nobs, r, term, _, info = batch.step(actions)
        out.append((obs, actions, r, info["final_obs"], term, mask, info["final_mask"]))
        obs, mask = nobs, info["action_mask"]
    return out


def timed(fn, seconds: float, warmup: int = 3) -> float:
    """Median calls/s of ``fn`` over three windows of ``seconds`` / 3."""
    for _ in range(warmup):
        fn()
    rates = []
    for _ in range(3):
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds / 3:
            fn()
            n += 1
        rates.append(n / (time.perf_counter() - t0))
    return statistics.median(rates)


def bench_updates(agent, buffer: ReplayBuffer, batch: int, seconds: float) -> float:
    return timed(lambda: agent.update(buffer.sample(batch), entropy_fraction=0.5), seconds)


def bench_paper_loop(world, agent: Mosac, buffer: ReplayBuffer, batch: int, seconds: float) -> float:
    """One scenario, one update per env step: act with π^τ, step, store, update."""
    env = HarvestBatch(1, world=world)
    obs, info = env.reset(seed=123)
    state = {"obs": obs, "mask": info["action_mask"], "w": torch.tensor([[0.5, 0.5]])}

    def step():
        a = agent.act(torch.from_numpy(state["obs"]), state["w"], torch.from_numpy(state["mask"]).bool(),
                      temperature=2.0).numpy()
        nobs, r, term, _, inf = env.step(a)
        buffer.add(state["obs"], a, r, inf["final_obs"], term, state["mask"], inf["final_mask"])
        state["obs"], state["mask"] = nobs, inf["action_mask"]
        agent.update(buffer.sample(batch), entropy_fraction=0.5)
    return timed(step, seconds)


class Stopwatch:
    """Seconds spent in chosen calls of a trainer (wrapped on the instances, nothing else changes)."""

    def __init__(self):
        self.spent: dict[str, float] = {}

    def wrap(self, owner, method: str, label: str) -> None:
        inner = getattr(owner, method)

        def timed_call(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.spent[label] = self.spent.get(label, 0.0) + time.perf_counter() - t0
        setattr(owner, method, timed_call)


def bench_shipped(scenario, world, seconds: float, threads: int,
                  overrides: dict) -> tuple[float, float, TrainConfig, dict[str, float]]:
    """The shipped config's training loop on the threads it resolves to (as ``uav-morl train`` sets them), and the
    share of its time in each part of a step: acting, the demonstrator (planner tours), the simulator, storing,
    sampling, the updates. ``threads``: the count the other contenders run on, restored after; ``overrides``: config
    values that replace the shipped ones (``--shipped-threads``, ``--shipped-precision``)."""
    cfg = TrainConfig.load(ROOT / "params" / "train" / "mosac_tau.yaml")
    cfg = TrainConfig.from_mapping({**cfg.parameters(), "warmup_steps": 2000, **overrides})
    trainer = trainer_for(cfg, scenario, "/nonexistent-bench-output", resume=False, world=world)
    cfg = trainer.cfg                                                    # auto precision and threads resolved
    torch.set_num_threads(cfg.threads)
    while trainer.progress.step < cfg.warmup_steps + 100:
        trainer.collect_and_update()
    watch = Stopwatch()
    for owner, method, label in ((trainer.agent, "act", "acting (π^τ forward)"),
                                 (trainer.demonstrator, "act", "demonstrator (planner tours, Naive)"),
                                 (trainer.batch, "step", "simulator step (16 scenarios)"),
                                 (trainer.buffer, "add", "replay add"), (trainer.buffer, "sample", "replay sample"),
                                 (trainer.agent, "update", "updates")):
        watch.wrap(owner, method, label)
    s0, u0 = trainer.progress.step, trainer.progress.updates
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        trainer.collect_and_update()
    dt = time.perf_counter() - t0
    torch.set_num_threads(threads)
    shares = {**{label: spent / dt for label, spent in watch.spent.items()},
              "the rest (trainer bookkeeping)": 1 - sum(watch.spent.values()) / dt}
    return (trainer.progress.step - s0) / dt, (trainer.progress.updates - u0) / dt, cfg, shares


def bench_envelope(world, data, seconds: float) -> float | None:
    os.environ.setdefault("WANDB_MODE", "disabled")
    try:
        from morl_baselines.multi_policy.envelope.envelope import Envelope
    except ImportError as err:
        print(f"  (Envelope skipped: morl-baselines not importable here: {err})")
        return None
    from uav_morl.sim.env import HarvestEnv

    agent = Envelope(HarvestEnv(world=world), log=False, seed=0, device="cpu")
    for obs, a, r, nobs, term, _, _ in data:
        for e in range(len(a)):
            agent.replay_buffer.add(obs[e], a[e], r[e], nobs[e], float(term[e]))
    agent.global_step = 10_000
    return timed(agent.update, seconds)


def update_flops(agent: Mosac, buffer: ReplayBuffer, batch: int) -> float:
    """Floating-point operations of one update's matrix products (forward and backward), counted by torch."""
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with counter:
        agent.update(buffer.sample(batch), entropy_fraction=0.5)
    return float(counter.get_total_flops())


def sgemm_rate(rows: int, width: int, seconds: float, dtype: torch.dtype = torch.float32) -> float:
    """FLOP/s of torch's matrix product at the update's dominant shape: (rows × width) @ (width × width) for both
    critics at once (``bmm``, as :class:`~uav_morl.learn.networks.TwinCritic` runs it), in ``dtype``."""
    a, b = (torch.randn(2, n, width, dtype=dtype) for n in (rows, width))
    calls = timed(lambda: torch.bmm(a, b), seconds)
    return calls * 2 * 2 * rows * width * width


def cpu_line() -> str:
    """The CPU's vector capability as torch sees it, and whether it has AMX tiles / AVX-512 BF16 for bf16."""
    features = bf16_units(cpu_flags())
    units = f" + {', '.join(features)}" if features else ", no bf16 units"
    return f"{torch.backends.cpu.get_cpu_capability()}{units}"


def threads_label(threads: int) -> str:
    return f"{threads} thread{'s' * (threads > 1)}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=6.0, help="timing per contender")
    parser.add_argument("--batch", type=int, default=256, help="transitions per update (paper protocol)")
    parser.add_argument("--envelope", action="store_true", help="also time morl-baselines' Envelope")
    parser.add_argument("--threads", type=int, default=2,
                        help="torch threads of naive torch, the paper protocol loops and Envelope (the updates alone "
                             "run on 1 and 2; the shipped config on what its threads: auto resolves to)")
    parser.add_argument("--shipped-threads", type=int, default=None, help="the shipped config on these threads")
    parser.add_argument("--shipped-precision", default=None, choices=("float32", "bfloat16"),
                        help="the shipped config in this precision instead of its auto (the shipped policy was "
                             "trained in bfloat16)")
    parser.add_argument("--only", nargs="+", choices=PARTS, default=list(PARTS),
                        help="time these parts only: the updates alone, the paper protocol loop, the shipped config")
    parser.add_argument("--ceiling", action="store_true",
                        help="also count the update's matrix-product FLOPs and time sgemm at its shape: the "
                             "updates/s these cores could reach if the update were nothing but matrix products")
    args = parser.parse_args()
    scenario = Scenario.load()
    world = world_for(scenario)
    data = collect(world, 20_000)
    obs_dim = data[0][0].shape[1]
    buffer = ReplayBuffer(50_000, obs_dim, 5, 2, seed=0)
    for t in data:
        buffer.add(*t)
    hp = MosacHyperparameters(precision="float32")
    variants = {"float32": hp, "bf16 products": dataclasses.replace(hp, precision="bfloat16"),
                "float32, compiled losses": dataclasses.replace(hp, compile_losses=True),
                "bf16 products, compiled losses": dataclasses.replace(hp, precision="bfloat16", compile_losses=True)}
    print(f"replay: {len(buffer)} real transitions; update = batch {args.batch} × J = {hp.num_preferences} "
          f"preferences; 2 × 256 MLPs; torch {torch.__version__}, {os.cpu_count()} CPUs, {cpu_line()}, "
          f"OMP_WAIT_POLICY={os.environ['OMP_WAIT_POLICY']}")
    rows, updates = [], {}
    torch.set_num_threads(args.threads)
    envelope_first = bench_envelope(world, data, args.seconds) if args.envelope else None
    naive = bench_updates(NaiveMosac(obs_dim, 5, hp), buffer, args.batch, args.seconds)
    rows.append((f"naive torch, {threads_label(args.threads)}", naive))
    for label, params in variants.items() if "updates" in args.only else ():
        for threads in (1, 2):
            torch.set_num_threads(threads)
            agent = Mosac(obs_dim, 5, 2, params)
            t0 = time.perf_counter()
            agent.update(buffer.sample(args.batch), entropy_fraction=0.5)
            if params.compile_losses and threads == 1:
                print(f"  compile_losses ({label}): first update took {time.perf_counter() - t0:.1f} s")
            updates[label, threads] = bench_updates(agent, buffer, args.batch, args.seconds)
            rows.append((f"uav_morl Mosac, {label}, {threads} thread{'s' * (threads > 1)}", updates[label, threads]))
    torch.set_num_threads(args.threads)
    paper = {}
    for label in variants if "paper" in args.only else ():
        paper[label] = bench_paper_loop(world, Mosac(obs_dim, 5, 2, variants[label]), buffer, args.batch, args.seconds)
        rows.append((f"paper protocol loop (act+step+update), {label}, {threads_label(args.threads)}", paper[label]))
    if "shipped" in args.only:
        overrides = {k: v for k, v in (("threads", args.shipped_threads), ("precision", args.shipped_precision)) if v}
        shipped_steps, shipped_updates, cfg, shares = bench_shipped(scenario, world, args.seconds, args.threads,
                                                                    overrides)
        asked = TrainConfig.from_mapping({**TrainConfig.load(ROOT / "params" / "train" / "mosac_tau.yaml")
                                         .parameters(), **overrides})
    envelope = None
    if envelope_first:   # timed first and last, the faster kept: the ratios are the least favourable to MOSAC
        envelope_last = bench_envelope(world, data, args.seconds)
        envelope = max(envelope_first, envelope_last)
        print(f"  Envelope timed first and last: {envelope_first:.1f} and {envelope_last:.1f} updates/s; "
              f"the faster is the baseline")

    print(f"\n{'contender':80s} {'updates/s':>10s} {'× naive':>8s}" + (f" {'× Envelope':>11s}" if envelope else ""))
    for name, rate in rows:
        line = f"{name:80s} {rate:10.1f} {rate / naive:8.2f}"
        if envelope:
            line += f" {rate / envelope:11.2f}"
        print(line)
    if envelope:
        print(f"{'morl-baselines Envelope (defaults), ' + threads_label(args.threads):80s} {envelope:10.1f} {envelope / naive:8.2f} "
              f"{1.0:11.2f}")
    if "shipped" in args.only:
        print(f"\nshipped config ({cfg.num_envs} scenarios, batch {cfg.batch_size}, {cfg.updates_per_step:g} update/"
              f"env step, precision {asked.precision} -> {cfg.precision}, compiled losses {cfg.compile_losses}, "
              f"threads {asked.threads} -> {cfg.threads}): {shipped_steps:.0f} env-steps/s, {shipped_updates:.0f} "
              f"updates/s; of its time:")
        for label, share in shares.items():
            print(f"  {label:40s} {share:6.1%}")
    if paper:
        print("paper protocol: " + ", ".join(f"{rate:.0f} env-steps/s = updates/s ({label})"
                                             for label, rate in paper.items()))
    if paper and envelope:
        best = max(paper, key=paper.get)
        print(f"paper protocol, fastest ({best}): {paper[best] / envelope:.2f}× Envelope's updates/s")
    if args.ceiling and "updates" in args.only:
        flops = update_flops(Mosac(obs_dim, 5, 2, hp), buffer, args.batch)
        print(f"\nceiling: one update at batch {args.batch} × {hp.num_preferences} = {flops / 1e9:.2f} GFLOP of "
              f"matrix products; at that shape, {threads_label(args.threads)}:")
        for dtype, label in ((torch.float32, "float32"), (torch.bfloat16, "bf16 products")):
            rate = sgemm_rate(args.batch * hp.num_preferences, hp.hidden[0], args.seconds, dtype)
            ours = updates.get((label, args.threads))
            measured = f" (measured {ours:.1f}, {ours * flops / rate:.0%} of that ceiling)" if ours else ""
            print(f"  {label:14s} {rate / 1e9:7.1f} GFLOP/s -> at most {rate / flops:6.1f} updates/s if nothing else "
                  f"took time{measured}")


if __name__ == "__main__":
    sys.exit(main())
