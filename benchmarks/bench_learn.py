"""Learner throughput on CPU: MOSAC updates/s and env-steps/s, against baselines measured in the same process.

    python benchmarks/bench_learn.py [--seconds 8] [--batch 256] [--envelope] [--compile]

What is measured (one process, the same replay data collected from Harvest-v0 with random valid actions):

* ``naive torch``: the textbook layout of discrete SAC extended to MOSAC — two critic MLPs and two target MLPs
  as separate modules, default (per-tensor) Adam, the actor's loss recomputing both critics after their step.
* ``uav_morl``: the project's :class:`~uav_morl.learn.mosac.Mosac` — the twin critics as one stacked module
  (``baddbmm``), fused Adam, one Polyak ``lerp`` over three tensors, the critics' forward pass shared by the
  critic and actor losses; with 1 and 2 threads; optionally under ``torch.compile``.
* optionally under bf16 autocast (``--bf16``; pays only where the CPU has AMX or AVX-512 BF16);
* ``paper protocol`` loop: act with π^τ on one scenario, step it, store, one update — env-steps/s = updates/s.
* ``shipped config`` loop: params/train/mosac_tau.yaml (8 scenarios, batch 128, one update per env step).
* ``Envelope`` (``--envelope``, needs morl-baselines, e.g. ``.venv-baselines``): morl-baselines 1.3.0's
  Envelope at its defaults (4 × 256 MLP, batch 256, 4 sampled weights, prioritised replay) on the same env,
  ``update()`` timed after filling its buffer with the same transitions.

Each figure is the median of three timed windows. Ratios are against ``naive torch`` (and against Envelope).
"""

import argparse
import copy
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from uav_morl.learn.config import TrainConfig
from uav_morl.learn.mosac import (Mosac, MosacHyperparameters, actor_loss, alpha_loss, critic_loss, masked_policy,
                                  sample_preferences, soft_target, target_entropy)
from uav_morl.learn.networks import mlp
from uav_morl.learn.replay import ReplayBuffer
from uav_morl.learn.trainer import Trainer
from uav_morl.scenario import Scenario
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.world import world_for

ROOT = Path(__file__).resolve().parent.parent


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

    def update(self, obs, action, reward, next_obs, not_done, mask, next_mask, entropy_fraction):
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
    return timed(lambda: agent.update(*buffer.sample(batch), entropy_fraction=0.5), seconds)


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
        agent.update(*buffer.sample(batch), entropy_fraction=0.5)
    return timed(step, seconds)


def bench_shipped(scenario, world, seconds: float) -> tuple[float, float, TrainConfig]:
    cfg = TrainConfig.load(ROOT / "params" / "train" / "mosac_tau.yaml")
    cfg = TrainConfig.from_mapping({**cfg.parameters(), "warmup_steps": 2000})
    trainer = Trainer(cfg, scenario, "/nonexistent-bench-output", world=world)
    while trainer.progress.step < cfg.warmup_steps + 100:
        trainer.collect_and_update()
    s0, u0 = trainer.progress.step, trainer.progress.updates
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        trainer.collect_and_update()
    dt = time.perf_counter() - t0
    return (trainer.progress.step - s0) / dt, (trainer.progress.updates - u0) / dt, cfg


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=6.0, help="timing per contender")
    parser.add_argument("--batch", type=int, default=256, help="transitions per update (paper protocol)")
    parser.add_argument("--envelope", action="store_true", help="also time morl-baselines' Envelope")
    parser.add_argument("--compile", action="store_true", help="also time the update under torch.compile")
    parser.add_argument("--bf16", action="store_true", help="also time the update under bf16 autocast")
    args = parser.parse_args()
    scenario = Scenario.load()
    world = world_for(scenario)
    data = collect(world, 20_000)
    obs_dim = data[0][0].shape[1]
    buffer = ReplayBuffer(50_000, obs_dim, 5, 2, seed=0)
    for t in data:
        buffer.add(*t)
    hp = MosacHyperparameters()
    print(f"replay: {len(buffer)} real transitions; update = batch {args.batch} × J = {hp.num_preferences} "
          f"preferences; 2 × 256 MLPs; torch {torch.__version__}, {os.cpu_count()} CPUs")
    rows = []
    torch.set_num_threads(2)
    naive = bench_updates(NaiveMosac(obs_dim, 5, hp), buffer, args.batch, args.seconds)
    rows.append(("naive torch, 2 threads", naive))
    for threads in (1, 2):
        torch.set_num_threads(threads)
        rows.append((f"uav_morl Mosac, {threads} thread{'s' * (threads > 1)}",
                     bench_updates(Mosac(obs_dim, 5, 2, hp), buffer, args.batch, args.seconds)))
    torch.set_num_threads(2)
    if args.compile:
        agent = Mosac(obs_dim, 5, 2, hp)
        agent.actor = torch.compile(agent.actor)
        agent.critic = torch.compile(agent.critic)
        agent.target_critic = torch.compile(agent.target_critic)
        t0 = time.perf_counter()
        agent.update(*buffer.sample(args.batch), entropy_fraction=0.5)
        print(f"  torch.compile: first update took {time.perf_counter() - t0:.1f} s")
        rows.append(("uav_morl Mosac + torch.compile, 2 threads", bench_updates(agent, buffer, args.batch,
                                                                                args.seconds)))
    if args.bf16:
        agent = Mosac(obs_dim, 5, 2, hp)

        def bf16_update():
            with torch.autocast("cpu", dtype=torch.bfloat16):
                agent.update(*buffer.sample(args.batch), entropy_fraction=0.5)
        rows.append(("uav_morl Mosac + bf16 autocast, 2 threads", timed(bf16_update, args.seconds)))
    paper = bench_paper_loop(world, Mosac(obs_dim, 5, 2, hp), buffer, args.batch, args.seconds)
    rows.append(("paper protocol loop (act+step+update), 2 threads", paper))
    shipped_steps, shipped_updates, cfg = bench_shipped(scenario, world, args.seconds)
    envelope = bench_envelope(world, data, args.seconds) if args.envelope else None

    print(f"\n{'contender':52s} {'updates/s':>10s} {'× naive':>8s}" + (f" {'× Envelope':>11s}" if envelope else ""))
    for name, rate in rows:
        line = f"{name:52s} {rate:10.1f} {rate / naive:8.2f}"
        if envelope:
            line += f" {rate / envelope:11.2f}"
        print(line)
    if envelope:
        print(f"{'morl-baselines Envelope (defaults), 2 threads':52s} {envelope:10.1f} {envelope / naive:8.2f} "
              f"{1.0:11.2f}")
    print(f"\nshipped config ({cfg.num_envs} scenarios, batch {cfg.batch_size}, {cfg.updates_per_step:g} update/"
          f"env step): {shipped_steps:.0f} env-steps/s, {shipped_updates:.0f} updates/s")
    print(f"paper protocol: {paper:.0f} env-steps/s = {paper:.0f} updates/s")


if __name__ == "__main__":
    sys.exit(main())
