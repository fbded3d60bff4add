"""Training MOSAC / MOSAC-τ on the batched simulator (Alg. 1), with evaluation, checkpoints and exact resume.

The run folder holds ``config.yaml`` (the config as run: ``auto`` precision and threads as they were resolved at the
run's start, with what was asked for and why in its header, :mod:`uav_morl.learn.arithmetic`), ``metrics.jsonl`` and ``metrics.csv`` (one row per
evaluation), ``curves.png`` (hypervolume, EUM and sparsity against steps, redrawn at every evaluation),
``policy.pt`` (the latest actor and critics with metadata, what ``evaluate`` and the policy server load),
``best.pt`` (the evaluation with the highest greedy hypervolume) and ``trainer_state.pt`` (the replay buffer, the
scenarios in flight and every generator: resuming from it continues the run bit for bit).
"""

import csv
import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
import yaml
from tqdm import tqdm

from uav_morl import UserError
from uav_morl.evaluation.figures import curves_figure
from uav_morl.evaluation.fronts import evaluate_preference_policy
from uav_morl.evaluation.pacing import Pacing
from uav_morl.learn import arithmetic, checkpoint
from uav_morl.learn.config import TRAINER_NODE, ConfigError, TrainConfig, as_run, short, without_retired
from uav_morl.learn.demonstrator import Demonstrator
from uav_morl.learn.mosac import Mosac
from uav_morl.learn.replay import ReplayBuffer
from uav_morl.scenario import Scenario
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.family import Family
from uav_morl.sim.observation import observation_size
from uav_morl.sim.uav import NUM_ACTIONS
from uav_morl.sim.world import World, world_for

METRIC_COLUMNS = ["step", "updates", "wall_s", "steps_per_s", "updates_per_s", "temperature", "entropy_target",
                  "alpha", "loss_q", "loss_pi", "train_data", "train_battery",
                  "greedy_hypervolume", "greedy_eum", "greedy_eu_max", "greedy_sparsity",
                  "stochastic_hypervolume", "stochastic_eum", "stochastic_eu_max", "stochastic_sparsity"]


@dataclass
class Progress:
    step: int = 0
    updates: int = 0
    update_credit: float = 0.0
    wall_s: float = 0.0
    eval_s: float = 0.0          # of wall_s, the time spent evaluating (training time = wall_s − eval_s)
    best_hv: float = -1.0


def agent_policy(agent: Mosac, greedy: bool, generator: torch.Generator | None = None):
    """A batch policy ``act(obs, mask, preference)`` from the agent's deployed actor (τ = 1; the averaged actor
    with ``actor_average``)."""

    def act(obs, mask, preference):
        with torch.no_grad():
            return agent.act(torch.from_numpy(obs), torch.from_numpy(np.asarray(preference, np.float32)),
                             torch.from_numpy(mask).bool(), greedy=greedy, generator=generator,
                             deployed=True).numpy()
    return act


class Trainer:
    """One training run: the agent, its replay, the batched scenarios, the generators and the run folder ``out``.

    ``demonstrator`` flies the guided missions (``guided_missions`` > 0 needs one; see
    :class:`uav_morl.learn.demonstrator.Demonstrator`). With ``snapshots`` the deployed policy of every evaluation
    is kept as ``snapshots/step_NNNNNNN.pt`` for ``uav-morl select`` and ``uav-morl average`` (bookkeeping only: it
    draws no random numbers, so a run with snapshots trains bit for bit the same).
    """

    def __init__(self, config: TrainConfig, scenario: Scenario, out: str | Path,
                 demonstrator: Demonstrator | None = None, world: World | None = None, snapshots: bool = False,
                 family: Family | None = None):
        if config.guided_missions > 0 and demonstrator is None:
            raise ValueError(f"training parameter 'guided_missions' = {config.guided_missions!r} needs a demonstrator "
                             f"to fly them (uav_morl.drivers.training.demonstrator_for)")
        if bool(config.family) != (family is not None):
            raise ValueError(f"training parameter 'family' = {config.family!r} and the family handed in "
                             f"({'none' if family is None else 'one'}) disagree")
        self.family = family
        # the replay's observations: the family's widest missions (the others padded with absent devices)
        obs_dim = observation_size(family.num_devices[1] if family is not None else scenario.num_devices)
        # auto precision and threads are chosen here, once per run (a resumed run is handed its start's choice)
        config, self.choices = arithmetic.resolve(config, obs_dim, NUM_ACTIONS, 2)
        self.cfg, self.scenario, self.out = config, scenario, Path(out)
        self.demonstrator, self.snapshots = demonstrator, snapshots
        self.world = world if world is not None else world_for(scenario)
        self.agent = Mosac(obs_dim, NUM_ACTIONS, 2, config.hyperparameters(), seed=config.seed)
        self.buffer = ReplayBuffer(config.buffer_size, obs_dim, NUM_ACTIONS, 2, seed=config.seed + 1,
                                   gamma=config.gamma, streams=config.num_envs, returns=config.imitates)
        self.batch = HarvestBatch(config.num_envs, world=self.world, exploring_starts=config.exploring_starts) \
            if family is None else HarvestBatch(config.num_envs, family=family)
        self.rng = np.random.default_rng(config.seed + 2)            # warm-up actions, behaviour preferences
        self.act_generator = torch.Generator().manual_seed(config.seed + 3)
        self.eval_generator = torch.Generator().manual_seed(config.seed + 4)
        self.obs, info = self.batch.reset(seed=config.seed * config.num_envs)
        self.mask = info["action_mask"]
        self.preference = self._draw_preferences(config.num_envs)
        self._start_missions(range(config.num_envs))
        self.guided = np.zeros(config.num_envs, np.bool_)     # missions flown by the demonstrator (guided_missions)
        self.planned = np.zeros(config.num_envs, np.bool_)    # rows a planned tour flew at the last step
        self.progress = Progress()
        self.last_losses: dict[str, torch.Tensor] = {}
        self.train_episodes: list[tuple[float, float]] = []
        self.last_reports: dict[str, Any] = {}       # the latest evaluation's fronts, by mode (greedy, stochastic)

    # --- Alg. 1 -------------------------------------------------------------------------------------------
    def _draw_preferences(self, n: int) -> np.ndarray:
        """Behaviour preferences w ~ D_W, uniform on the simplex: normalised exponential draws (Alg. 1 step 5)."""
        e = self.rng.exponential(size=(n, 2))
        return (e / e.sum(axis=1, keepdims=True)).astype(np.float32)

    def _start_missions(self, envs) -> None:
        """New missions in the scenarios ``envs``: the demonstrator draws the rule that would fly each."""
        if self.demonstrator is not None:
            for e in envs:
                self.demonstrator.start(int(e), self.rng, self.batch.missions[e])

    def _behaviour(self) -> np.ndarray:
        """Alg. 1 step 8: a ~ π^τ(·|s, w); uniformly random valid actions during the warm-up, the demonstrator's in
        the guided missions."""
        p = self.progress
        self.planned[:] = False
        uniform = (self.rng.random(self.mask.shape) * self.mask).argmax(axis=1)
        if p.step < self.cfg.warmup_steps and not self.cfg.start_from:     # a loaded actor flies its own warm-up
            return uniform
        actions = self.agent.act(torch.from_numpy(self.obs), torch.from_numpy(self.preference),
                                 torch.from_numpy(self.mask).bool(), temperature=self.cfg.temperature(p.step),
                                 generator=self.act_generator).numpy()
        if self.guided.any():
            actions = np.where(self.guided, self._guided(uniform), actions)
        return actions

    def _guided(self, uniform: np.ndarray) -> np.ndarray:
        """The demonstrator's actions in the guided missions, each replaced by a uniformly random valid one with the
        probability it gives (one draw per scenario whatever the probabilities, so the stream is the same)."""
        actions, planned, chance = self.demonstrator.act(self.guided, self.obs, self.mask, self.batch.state,
                                                         self.preference)
        self.planned = planned & self.guided
        explore = self.rng.random(len(uniform)) < chance
        return np.where(explore | ~self.guided, uniform, actions)

    def collect_and_update(self) -> None:
        """One step of every scenario (Alg. 1 steps 7–11), then the updates it pays for (steps 12–18)."""
        cfg, p = self.cfg, self.progress
        actions = self._behaviour()
        guided_before = self.guided.copy()
        obs, reward, terminated, truncated, info = self.batch.step(actions)
        # self_imitation_source: planned — only missions flown by a planned tour
        eligible = self.planned if cfg.self_imitation_source == "planned" else None
        self.buffer.add(self.obs, actions, reward, info["final_obs"], terminated, self.mask, info["final_mask"],
                        ends=terminated | truncated, eligible=eligible)
        self.obs, self.mask = obs, info["action_mask"]
        if "episode_done" in info:
            done = info["episode_done"]
            self.preference[done] = self._draw_preferences(len(done))      # Alg. 1 step 5, per scenario
            for e in done:
                self._start_missions([e])
                if cfg.guided_missions > 0:
                    self.guided[e] = self.rng.random() < cfg.guided_missions
            # the policy's own missions from p_I only (not exploring starts, not guided)
            self.train_episodes += [(float(r[0]), float(r[1])) for e, r, x in
                                    zip(done, info["episode"], info["episode_exploring"])
                                    if not x and not guided_before[e]]
            self.train_episodes = self.train_episodes[-200:]
        p.step += cfg.num_envs
        if p.step < cfg.warmup_steps:
            return
        self.update_for_steps(cfg.num_envs)

    def update_for_steps(self, steps: int) -> None:
        """The gradient updates ``steps`` environment steps pay for (``updates_per_step`` each; Alg. 1 12–18)."""
        cfg, p = self.cfg, self.progress
        p.update_credit += steps * cfg.updates_per_step
        fraction = cfg.entropy_fraction(p.step)
        while p.update_credit >= 1.0:
            self.last_losses = self.agent.update(self.buffer.sample(cfg.batch_size), fraction,
                                                 critics_only=p.updates < cfg.critic_warmup_updates)
            p.update_credit -= 1.0
            p.updates += 1

    def start_from(self, path: str | Path) -> None:
        """A new run's actor from the policy checkpoint ``path`` (``start_from``): its online actor where it carries
        one (an averaged policy's), else its actor; the average starts from its actor. The checkpoint's networks
        must be this config's: another encoder, device order or widths is refused naming the key."""
        named = f"training parameter 'start_from' = {short(self.cfg.start_from)}"
        if not Path(path).is_file():
            raise ConfigError(f"{named}: no file at {short(str(path), 120)}")
        payload = checkpoint.load(path)
        if not isinstance(payload, dict) or not isinstance(payload.get("meta"), dict) or "actor" not in payload:
            raise ConfigError(f"{named}: not a policy checkpoint (it has no actor)")
        meta = payload["meta"]
        checkpoint.check_metadata(meta, path)
        for key, default in (("encoder", "mlp"), ("device_order", "fixed"), ("hidden", None)):
            theirs, ours = meta.get(key, default), getattr(self.cfg, key)
            if theirs != ours:
                raise ConfigError(f"{named}: its actor has {key} {short(theirs)}, this config {short(ours)}")
        checkpoint.load_state(self.agent.actor, payload.get("online_actor", payload["actor"]), path)
        if self.cfg.actor_average > 0:
            checkpoint.load_state(self.agent.average_actor, payload["actor"], path)

    # --- evaluation ---------------------------------------------------------------------------------------
    def evaluate(self) -> dict[str, Any]:
        row: dict[str, Any] = {}
        for mode, greedy in (("greedy", True), ("stochastic", False)):
            report = evaluate_preference_policy(self.world, agent_policy(self.agent, greedy, self.eval_generator),
                                                f"{self.cfg.name} ({mode})", placements=self.cfg.eval_placements)
            self.last_reports[mode] = report
            for key in ("hypervolume", "eum", "eu_max", "sparsity"):
                row[f"{mode}_{key}"] = report.metrics[key]
            row[f"{mode}_data_at_data_end"], row[f"{mode}_battery_at_energy_end"] = report.ends()
        return row

    # --- persistence --------------------------------------------------------------------------------------
    def policy_payload(self) -> dict[str, Any]:
        meta = checkpoint.policy_metadata(self.scenario, self.cfg.hidden, self.cfg.name, self.progress.step)
        meta["config"] = self.cfg.parameters()
        meta["device_order"] = self.cfg.device_order          # how the actor reads the devices (MosacPolicy.load)
        meta["encoder"] = self.cfg.encoder
        if self.family is not None:          # the scenarios the policy answers for (MosacPolicy.load checks them)
            meta["family"] = self.family.as_dict()
        payload = {"meta": meta, "actor": self.agent.deployed_actor.state_dict(),
                   "critic": self.agent.critic.state_dict()}
        if self.cfg.actor_average > 0:      # the averaged actor ships; the online one rides along for diagnosis
            payload["online_actor"] = self.agent.actor.state_dict()
        return payload

    def state_dict(self) -> dict[str, Any]:
        st = self.batch.state
        return {
            "agent": self.agent.state_dict(),
            "optimizers": {"critic": self.agent.critic_opt.state_dict(), "actor": self.agent.actor_opt.state_dict(),
                           "alpha": self.agent.alpha_opt.state_dict()},
            "agent_generator": self.agent.generator.get_state(),
            "act_generator": self.act_generator.get_state(),
            "eval_generator": self.eval_generator.get_state(),
            "buffer": self.buffer.state_dict(),
            "batch": _tensors(self.batch.state_dict()),
            "rng": self.rng.bit_generator.state,
            "preference": torch.from_numpy(self.preference.copy()),
            "progress": vars(self.progress).copy(),
            "train_episodes": [list(e) for e in self.train_episodes],
            "warmup_rules": self.demonstrator.state() if self.demonstrator is not None else [],   # its missions' rules
            "guided": torch.from_numpy(self.guided.copy()),
            "config": self.cfg.parameters(),
            "arithmetic": [dataclasses.asdict(c) for c in self.choices],     # what auto became at the start, and why
            "scenario_fingerprint": self.scenario.fingerprint(),
            "family": self.family.as_dict() if self.family is not None else None,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["scenario_fingerprint"] not in self.scenario.fingerprints():     # by content, or the legacy one
            raise checkpoint.CheckpointMismatch("trainer state was saved for another scenario")
        if state.get("family") != (self.family.as_dict() if self.family is not None else None):
            raise checkpoint.CheckpointMismatch("trainer state was saved for another scenario family")
        self.agent.load_state_dict(state["agent"])
        self.agent.critic_opt.load_state_dict(state["optimizers"]["critic"])
        self.agent.actor_opt.load_state_dict(state["optimizers"]["actor"])
        self.agent.alpha_opt.load_state_dict(state["optimizers"]["alpha"])
        self.agent.generator.set_state(state["agent_generator"])
        self.act_generator.set_state(state["act_generator"])
        self.eval_generator.set_state(state["eval_generator"])
        self.buffer.load_state_dict(state["buffer"])
        self.batch.load_state_dict(_arrays(state["batch"]))
        self.rng.bit_generator.state = state["rng"]
        self.obs, self.mask = self.batch.obs.copy(), self.batch.mask.copy()
        self.preference = state["preference"].numpy().copy()
        self.progress = Progress(**{k: v for k, v in state["progress"].items() if k in Progress.__dataclass_fields__})
        self.train_episodes = [tuple(e) for e in state["train_episodes"]]
        self.guided = state["guided"].numpy().copy()
        self.choices = [arithmetic.Choice(**c) for c in state.get("arithmetic", [])]
        if self.demonstrator is not None and state["warmup_rules"]:
            self.demonstrator.load_state(state["warmup_rules"])
        self._keep_rows_until(self.progress.step)

    def _keep_rows_until(self, step: int) -> None:
        """The run folder's metrics files keep the evaluations up to ``step``, the resumed state's: later ones were
        logged after that state was saved and are flown again."""
        path = self.out / "metrics.jsonl"
        if not path.exists():
            return
        rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        rows = [row for row in rows if row["step"] <= step]
        path.write_text("".join(json.dumps(row) + "\n" for row in rows))
        with open(self.out / "metrics.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=METRIC_COLUMNS)
            writer.writeheader()
            writer.writerows({k: row.get(k) for k in METRIC_COLUMNS} for row in rows)

    def save(self) -> None:
        checkpoint.save(self.out / "policy.pt", self.policy_payload())
        checkpoint.save(self.out / "trainer_state.pt", self.state_dict())

    # --- the loop -----------------------------------------------------------------------------------------
    def run(self, show_progress: bool = True, stop_after: int | None = None, pacing: Pacing | None = None,
            on_evaluation: Callable[[dict[str, Any]], None] | None = None,
            stop: Callable[[], bool] | None = None) -> Path:
        """Train to ``total_steps`` (or to ``stop_after`` steps, for tests of resume); returns the run folder.

        ``pacing`` (default: ``total_steps``, every ``eval_every`` steps) may end the run earlier, by steps or by
        seconds of training, and evaluate it by seconds of training instead; the run's end is always evaluated.
        ``on_evaluation`` receives each evaluation's row, after it is logged (a driver checkpoints there).
        ``stop``, asked after every step, ends the run there when it says so (``uav-morl train`` on a signal): its
        state is saved at that step, and a resumed run goes on from it as the uninterrupted one would."""
        cfg, p = self.cfg, self.progress
        pacing = pacing if pacing is not None else Pacing(cfg.total_steps, eval_every=cfg.eval_every)
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "config.yaml").write_text(arithmetic.header(self.choices) + yaml.safe_dump(
            {TRAINER_NODE: {"ros__parameters": cfg.parameters()}}, sort_keys=False, allow_unicode=True),
            encoding="utf-8")
        end = min(cfg.total_steps, pacing.steps, stop_after if stop_after is not None else cfg.total_steps)
        bar = tqdm(total=cfg.total_steps, initial=p.step, unit="step", dynamic_ncols=True, mininterval=2.0,
                   disable=not show_progress, desc=cfg.name)
        started, start_step, start_updates = time.perf_counter(), p.step, p.updates
        wall0 = p.wall_s
        last_step, last_train_s = p.step, p.wall_s - p.eval_s
        next_ckpt = (p.step // cfg.checkpoint_every + 1) * cfg.checkpoint_every
        while p.step < end:
            self.collect_and_update()
            bar.update(cfg.num_envs)
            p.wall_s = wall0 + time.perf_counter() - started
            train_s = p.wall_s - p.eval_s
            over = p.step >= cfg.total_steps or pacing.spent(p.step, train_s)
            if over or pacing.due(p.step, train_s, last_step, last_train_s):
                last_step, last_train_s = p.step, train_s
                row = self._log_evaluation(started, start_step, start_updates)
                bar.set_postfix(hv=f"{row['greedy_hypervolume']:.3f}", eum=f"{row['greedy_eum']:.3f}",
                                upd_s=f"{row['updates_per_s']:.0f}", refresh=False)
                if on_evaluation is not None:
                    on_evaluation(row)
            if over or p.step >= end or (stop is not None and stop()):
                break                                   # saved once, below
            if p.step >= next_ckpt:
                next_ckpt += cfg.checkpoint_every
                self.save()
        bar.close()
        self.save()
        return self.out

    def _log_evaluation(self, started: float, start_step: int, start_updates: int) -> dict[str, Any]:
        p = self.progress
        elapsed = max(time.perf_counter() - started, 1e-9)
        recent = np.array(self.train_episodes[-100:]) if self.train_episodes else np.zeros((1, 2))
        row = {"step": p.step, "updates": p.updates, "wall_s": round(p.wall_s, 1),
               "steps_per_s": (p.step - start_step) / elapsed, "updates_per_s": (p.updates - start_updates) / elapsed,
               "temperature": self.cfg.temperature(p.step), "entropy_target": self.cfg.entropy_fraction(p.step),
               "alpha": self.agent.alpha, "loss_q": float(self.last_losses.get("loss_q", float("nan"))),
               "loss_pi": float(self.last_losses.get("loss_pi", float("nan"))),
               **{k: float(self.last_losses[k]) for k in ("sil_active", "sil_actor", "sil_critic")
                  if k in self.last_losses},
               "train_data": float(recent[:, 0].mean()), "train_battery": float(recent[:, 1].mean())}
        row["train_s"] = round(p.wall_s - p.eval_s, 2)      # wall-clock of training alone, up to this evaluation
        evaluating = time.perf_counter()
        row.update(self.evaluate())
        p.eval_s += time.perf_counter() - evaluating
        with open(self.out / "metrics.jsonl", "a") as fh:
            fh.write(json.dumps(row) + "\n")
        new = not (self.out / "metrics.csv").exists()
        with open(self.out / "metrics.csv", "a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=METRIC_COLUMNS)
            if new:
                writer.writeheader()
            writer.writerow({k: row.get(k) for k in METRIC_COLUMNS})
        rows = [json.loads(line) for line in (self.out / "metrics.jsonl").read_text().splitlines()]
        curves_figure(self.out / "curves.png", rows, f"{self.cfg.name}: held-out evaluations during training "
                                                     f"({self.cfg.eval_placements} placements × 101 preferences)")
        best = row["greedy_hypervolume"] > p.best_hv
        if best or self.snapshots:
            payload = self.policy_payload()             # built once when it is both the best and a snapshot
            if best:
                p.best_hv = row["greedy_hypervolume"]
                checkpoint.save(self.out / "best.pt", payload)
            if self.snapshots:
                checkpoint.save(snapshot_path(self.out, p.step), payload)
        return row


def snapshot_path(run: str | Path, step: int) -> Path:
    """Where a run started with snapshots keeps the deployed policy evaluated at ``step``."""
    return Path(run) / "snapshots" / f"step_{step:07d}.pt"


def snapshot_step(path: str | Path) -> int:
    """The step a snapshot file is named after, the inverse of :func:`snapshot_path` (``step_0700000.pt`` → 700000)."""
    return int(Path(path).stem.split("_", 1)[1])


def snapshot_paths(run: str | Path) -> list[Path]:
    """A run's snapshots, in step order (the names are zero-padded)."""
    return sorted(snapshot_path(run, 0).parent.glob("step_*.pt"))


def _tensors(value):
    """numpy arrays → tensors, recursively (checkpoints hold tensors and plain data only)."""
    if isinstance(value, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(value))
    if isinstance(value, dict):
        return {k: _tensors(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_tensors(v) for v in value]
    return value


def _arrays(value):
    if isinstance(value, torch.Tensor):
        return value.numpy()
    if isinstance(value, dict):
        return {k: _arrays(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_arrays(v) for v in value]
    return value


class ResumeRefused(UserError, ValueError):
    """A run folder that cannot be continued as asked: started with another config, or already past the budget."""


def resume_or_start(config: TrainConfig, scenario: Scenario, out: str | Path,
                    demonstrator: Demonstrator | None = None, resume: bool = True, snapshots: bool = False,
                    world: World | None = None, family: Family | None = None,
                    start_from: str | Path | None = None) -> Trainer:
    """A trainer for ``out``: resumed from its ``trainer_state.pt`` when there is one (and ``resume``), else new;
    a new one whose config names ``start_from`` starts from the actor of ``start_from``, that file resolved."""
    state_path = Path(out) / "trainer_state.pt"
    state = checkpoint.load(state_path) if resume and state_path.exists() else None
    if state is not None:
        saved = as_run(without_retired(state["config"]))
        config = arithmetic.adopt(config, saved)        # auto precision and threads: what the run chose at its start
    trainer = Trainer(config, scenario, out, demonstrator, world=world, snapshots=snapshots, family=family)
    if state is not None:
        # a run may be extended (a larger total_steps), relabelled (name), or go on drawing from another family
        # file whose members are the run's (another weighting: load_state_dict refuses other members); any other
        # change would make the resumed run a different one
        defaults = TrainConfig().parameters()   # keys the run's state does not name take their defaults
        changed = [k for k, v in config.parameters().items()
                   if saved.get(k, defaults[k]) != v and k not in ("total_steps", "name", "family")]
        if bool(saved.get("family", defaults["family"])) != bool(config.family):
            changed.append("family")
        if changed:
            raise ResumeRefused(f"{state_path}: the run was started with another config (differs in: "
                             f"{', '.join(changed)}); use a new --out or --no-resume")
        trainer.load_state_dict(state)
        if trainer.progress.step >= config.total_steps:
            raise ResumeRefused(f"{state_path}: the run is already at step {trainer.progress.step:,}; pass a larger "
                             f"--total-steps to extend it")
    elif config.start_from:
        if start_from is None:
            raise ValueError(f"training parameter 'start_from' = {config.start_from!r} needs the file resolved "
                             f"(resume_or_start's start_from)")
        trainer.start_from(start_from)
    return trainer
