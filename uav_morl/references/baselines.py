"""morl-baselines' Envelope and GPI-LS on ``uav_morl/Harvest-v0``, measured by this project's protocol (DESIGN.md §5).

Both learners run at morl-baselines 1.3.0's DEFAULT hyperparameters (the library's constructor and ``train()``
defaults; only ``log=False``, ``seed`` and ``device="cpu"`` are passed, plus for GPI-LS the two arguments its
``train()`` demands and ``checkpoints=False``). Every ``eval_every`` environment steps and at the end, the greedy
policy — the agent's own ``eval(obs, w)``, one row at a time — is evaluated by DESIGN.md §4
(:func:`~uav_morl.evaluation.fronts.evaluate_preference_policy`: W_test, held-out placements, undiscounted
returns), exactly as MOSAC is, so the fronts compare on equal terms.

**Action masks.** The baselines do not know ``info["action_mask"]``: they may ask for a masked action, which the
environment refuses (the UAV hovers, or heads for p_F when hovering is infeasible too). That is part of the
comparison — MOSAC masks its policy, the baselines learn the refusals from experience — not a defect here.

**Interleaving evaluation.** The library's ``train()`` loops evaluate only when wandb logging is on, and calling
``train()`` in segments does not continue a run: Envelope's ``train()`` resets the environment (cutting the
episode in flight) and draws a new preference, and GPI-LS's ``train()`` builds a new ``LinearSupport`` (its
weight support and corner-weight queue restart from the extrema) and its iteration count from scratch. So each
learner's ``train()`` is called ONCE, on the training environment wrapped in :class:`StepCounter`: before the
library's step n + 1, with n a multiple of ``eval_every``, the wrapper calls the evaluation. At that point the
agent has fully processed step n (the transition is in its replay buffer, its update for step n is done) and the
evaluation touches neither the training environment nor any generator the agent or its replay buffer draws from
(``eval`` is greedy; GPI's dropout is off in ``eval``; the evaluation episodes run in their own
:class:`~uav_morl.sim.batch.HarvestBatch`), so how often one evaluates does not change the run (the tests check
it). The evaluation's time is left out of ``wall_s``; the final evaluation runs after ``train()`` returns.

**Exactly ``total_steps`` steps.** Envelope's ``train(total_timesteps)`` flies exactly that many steps. GPI-LS's
``train()`` runs ``total_timesteps // timesteps_per_iter`` iterations (10 000 steps each by default: a shorter
run would silently train 0 steps), so it is given whole iterations enough to cover the budget and the wrapper
stops it by raising :class:`BudgetSpent` when the library asks for step ``total_steps + 1``: the last iteration
is cut short where the budget ends (the weight-support bookkeeping that follows a complete iteration is not
reached). The count is asserted at the end. Gradient updates are counted by a post-step hook on the agent's
optimizer (one ``step()`` per gradient update), which also shows that ``log=False`` leaves training intact.

**GPI-LS's own evaluations.** GPI-LS selects its next weight by evaluating its GPI policy
(``num_eval_episodes_for_front`` = 5 episodes per weight): after each complete iteration for every weight of that
iteration's set (support, up to 4 corner weights, the iteration's weight), and before the next iteration the
whole corner set once per corner weight (quadratic in the corners). Those episodes are part of the algorithm, so
they fly on a second environment (seeded ``seed + 1``) and count in ``wall_s``, but not in ``step`` (the
training steps); their number is logged at each evaluation. Runs shorter than one iteration (10 000 steps) make
none. The library prints its weight-selection progress ("Next weight vector: ...", "CCS: ...") to stdout.

**Defaults (morl-baselines 1.3.0, read from its source).**

* Envelope: Q-network conditioned on w (input obs ‖ w), 4 × 256 ReLU MLP → 5 actions × 2 objectives; Adam,
  lr 3e-4; batch 256 transitions × ``num_sample_w`` = 4 Gaussian-sampled preferences (1024 rows); envelope target
  over those 4; γ = 0.99; hard target update every 200 steps (τ = 1); gradient-norm clip 1.0; prioritised replay
  (α = 0.6), buffer 10⁶; uniform random actions for the first ``learning_starts`` = 100 steps, then ε-greedy with
  ε = 0.01 fixed; 1 gradient update per env step from step 100; homotopy λ = 0 (no decay steps set); ``train()``:
  a new Gaussian-sampled preference every episode.
* GPI-LS (GPI-PD without the dynamics model and without the GPI-prioritised target): 2 Q-networks (clipped-min
  target), each: obs → 256 and w → 256 (Linear + ReLU), elementwise product, then 3 × 256 (Linear, dropout 0.01,
  LayerNorm, ReLU) → 5 × 2; Adam, lr 3e-4; batch 128 (doubled: half with the iteration's weight, half with
  weights drawn from the support set); γ = 0.99; Huber loss (min priority 0.01); hard target update every 1000
  steps; no gradient clipping; prioritised replay (α = 0.6), buffer 10⁶; random actions for 100 steps, then
  ε = 0.01 fixed with GPI action selection; 1 gradient update per env step from step 100, 20 from step 5000
  (``dynamics_rollout_starts``, which gates the update count even without dynamics); ``train()``: 10 000 steps
  per iteration, ``weight_selection_algo="gpi-ls"``, a weight from the support set per episode.

**Library quirks handled (DESIGN.md §5).** wandb is imported unconditionally: ``WANDB_MODE=disabled`` is set
before the import, and ``log=False`` keeps ``wandb.init`` (which would force ``mode="online"``) from running.
GPI-LS checkpoints into the working directory by default: ``checkpoints=False`` (nothing is written outside
``out``; tested). Seeding: ``seed_everything(seed)`` (Python, NumPy and torch global generators, which the replay
buffers and GPI-LS's weight draws use) plus the agent's ``seed`` (its own generator), the environment's first
``reset(seed=...)`` and ``action_space.seed(seed)`` (the library's random actions). Preferences are passed as
float arrays. No MO-Gymnasium ``LinearReward`` wrapper or ``gym.make`` is used, so gymnasium's ``check_env`` never
runs on it. Torch's thread count is left as the caller set it.
"""

import contextlib
import csv
import inspect
import io
import json
import os
import time
from pathlib import Path
from typing import Any, Callable

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

from uav_morl.evaluation.fronts import EVAL_SEED_BASE, BatchPolicy, FrontReport, evaluate_preference_policy
from uav_morl.evaluation.metrics import REFERENCE_POINT
from uav_morl.evaluation.pacing import Pacing
from uav_morl.evaluation.report import write_front_csv
from uav_morl.sim.env import HarvestEnv
from uav_morl.sim.world import World

ALGORITHMS = ("envelope", "gpi-ls", "morld")
LABELS = {"envelope": "Envelope", "gpi-ls": "GPI-LS", "morld": "MORL/D"}
METRIC_COLUMNS = ["step", "wall_s", "updates", "greedy_hypervolume", "greedy_eum", "greedy_eu_max",
                  "greedy_sparsity"]
INSTALL_HINT = ("pip install .[baselines]  (morl-baselines 1.3.0; its pycddlib 2.1.6 builds from source and needs "
                "libgmp-dev)")


class BudgetSpent(Exception):
    """The library asked for a step beyond the budget: the run is over."""


class StepCounter(gym.Wrapper):
    """Counts environment steps; refuses step ``budget + 1``, or any step once ``spent()`` says the time budget is
    over (:class:`BudgetSpent`); before step n + 1, when ``due(n)`` holds, calls ``checkpoint(n)``.
    ``budget=None``: count only. ``start`` is the count a resumed run starts from."""

    def __init__(self, env: gym.Env, budget: int | None = None, due: Callable[[int], bool] | None = None,
                 checkpoint: Callable[[int], None] | None = None, bar: tqdm | None = None, start: int = 0,
                 spent: Callable[[], bool] | None = None):
        super().__init__(env)
        self.count = start
        self.budget, self.due, self.checkpoint, self.bar, self.spent = budget, due, checkpoint, bar, spent

    def step(self, action):
        if self.count == self.budget or (self.spent is not None and self.spent()):
            raise BudgetSpent
        if self.checkpoint is not None and self.count > 0 and self.due(self.count):
            self.checkpoint(self.count)
        result = self.env.step(action)
        self.count += 1
        if self.bar is not None:
            self.bar.update()
        return result


class UpdateCounter:
    """Gradient updates so far: the steps of the agent's critic optimizer(s) (one per update), counted by a post-step
    hook (MORL/D: the sum over its members)."""

    def __init__(self, *optimizers):
        self.count = 0
        for optimizer in optimizers:
            optimizer.register_step_post_hook(self._counted)

    def _counted(self, optimizer, args, kwargs) -> None:
        self.count += 1


def greedy_policy(agent) -> BatchPolicy:
    """The agent's own greedy ``eval(obs, w)`` as a batch policy (the mask is not the agent's to use), in one call for
    Envelope and GPI-LS (the same argmax as their ``eval`` row by row; tested). MORL/D answers a preference
    with the member whose weights are nearest it, acting on its actor's most likely action (its members' own
    ``eval`` samples)."""
    if hasattr(agent, "population"):
        weights = np.array([p.weights for p in agent.population], dtype=np.float64)

        def act(obs: np.ndarray, mask: np.ndarray, preference: np.ndarray) -> np.ndarray:
            nearest = np.argmin(((np.asarray(preference)[:, None, :] - weights[None]) ** 2).sum(-1), axis=1)
            actions = np.empty(len(obs), np.int64)
            with torch.no_grad():
                for member in np.unique(nearest):
                    rows = nearest == member
                    logits = agent.population[member].wrapped.actor(torch.as_tensor(obs[rows]).float())
                    actions[rows] = logits.argmax(dim=1).numpy()
            return actions
        return act

    if hasattr(agent, "q_nets") and agent.use_gpi:
        # GPI-LS's eval(obs, w) is its GPI action over the weight support M: the action of the best (w_i, a) by
        # w · Q(obs, w_i)[a], the first network in eval mode (its gpi_action), here for every row in one call
        def act(obs: np.ndarray, mask: np.ndarray, preference: np.ndarray) -> np.ndarray:
            net = agent.q_nets[0]
            net.eval()
            try:
                with torch.no_grad():
                    w = torch.as_tensor(np.asarray(preference), dtype=torch.float32)            # (B, R)
                    support = torch.stack(list(agent.weight_support))                          # (S, R)
                    rows, count = len(obs), len(support)
                    o = torch.as_tensor(obs, dtype=torch.float32).repeat(count, 1)             # (S·B, D)
                    q = net(o, support.repeat_interleave(rows, dim=0))
                    q = q.view(count, rows, agent.action_dim, agent.reward_dim)
                    best_q, best_a = torch.einsum("br,sbar->sba", w, q).max(dim=2)               # (S, B)
                    chosen = best_q.argmax(dim=0)                                               # (B,)
                    return best_a[chosen, torch.arange(rows)].numpy().astype(np.int64)
            finally:
                net.train()
        return act

    if hasattr(agent, "q_net"):
        # Envelope's eval(obs, w) is argmax_a w · Q(obs, w)[a] (its max_action), here for every row in one call
        def act(obs: np.ndarray, mask: np.ndarray, preference: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                w = torch.as_tensor(np.asarray(preference), dtype=torch.float32)
                q = agent.q_net(torch.as_tensor(obs, dtype=torch.float32), w)
                return torch.einsum("br,bar->ba", w, q).argmax(dim=1).numpy().astype(np.int64)
        return act

    def act(obs: np.ndarray, mask: np.ndarray, preference: np.ndarray) -> np.ndarray:
        weights = np.asarray(preference, dtype=np.float32)
        return np.array([agent.eval(o, w) for o, w in zip(obs, weights)], dtype=np.int64)
    return act


class EvaluationLog:
    """Evaluates the agent by DESIGN.md §4 and writes ``metrics.csv`` / ``metrics.jsonl``; keeps the training
    wall-clock with the evaluations' time left out. A resumed run starts from the ``rows`` and ``wall_s`` of its
    checkpoint (rows written after that checkpoint are dropped from the files)."""

    def __init__(self, label: str, world: World, agent, placements: int, out: Path, updates: Callable[[], int],
                 log: Callable[[str], Any], bar: tqdm, selection_steps: Callable[[], int] | None,
                 rows: list[dict[str, Any]] | None = None, wall_s: float = 0.0):
        self.label, self.world, self.agent, self.placements, self.out = label, world, agent, placements, out
        self.updates, self.log, self.bar, self.selection_steps = updates, log, bar, selection_steps
        self.rows: list[dict[str, Any]] = list(rows or [])
        self.report: FrontReport | None = None
        self.wall0 = wall_s
        self.started = time.perf_counter()
        self.evaluation_s = 0.0
        self.on_evaluation: Callable[[dict[str, Any]], None] | None = None
        self._rewrite()

    def train_s(self) -> float:
        """Seconds of training so far (this run's and, resumed, its checkpoint's), evaluations left out."""
        return self.wall0 + time.perf_counter() - self.started - self.evaluation_s

    def last(self) -> tuple[int, float]:
        """The step and training seconds of the latest evaluation (0, 0.0 before the first)."""
        return (self.rows[-1]["step"], self.rows[-1]["wall_s"]) if self.rows else (0, 0.0)

    def __call__(self, step: int) -> None:
        began = time.perf_counter()
        wall_s = self.train_s()
        with torch.random.fork_rng():                  # an evaluation draws nothing from training's generators
            self.report = evaluate_preference_policy(self.world, greedy_policy(self.agent), self.label,
                                                     self.placements)
        m = self.report.metrics
        row = {"step": step, "wall_s": round(wall_s, 3), "updates": self.updates(),
               "greedy_hypervolume": m["hypervolume"], "greedy_eum": m["eum"], "greedy_eu_max": m["eu_max"],
               "greedy_sparsity": m["sparsity"]}
        self.rows.append(row)
        self._append(row)
        self.bar.set_postfix(hv=f"{m['hypervolume']:.3f}", eum=f"{m['eum']:.3f}", refresh=False)
        selection = f", {self.selection_steps()} weight-selection steps" if self.selection_steps else ""
        self.log(f"{self.label} step {step}: hypervolume {m['hypervolume']:.4f}, EUM {m['eum']:.4f}, "
                 f"{row['updates']} updates in {wall_s:.1f} s{selection}")
        if self.on_evaluation is not None:
            self.on_evaluation(row)
        self.evaluation_s += time.perf_counter() - began

    def _append(self, row: dict[str, Any]) -> None:
        with open(self.out / "metrics.jsonl", "a") as fh:
            fh.write(json.dumps(row) + "\n")
        new = not (self.out / "metrics.csv").exists()
        with open(self.out / "metrics.csv", "a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=METRIC_COLUMNS)
            if new:
                writer.writeheader()
            writer.writerow(row)

    def _rewrite(self) -> None:
        for name in ("metrics.jsonl", "metrics.csv"):
            (self.out / name).unlink(missing_ok=True)
        for row in self.rows:
            self._append(row)


def train_baseline(name: str, world: World, total_steps: int, seed: int, eval_every: int | None,
                   eval_placements: int, out, log=print, show_progress: bool = True,
                   on_final: Callable[[FrontReport], None] | None = None, *, seconds: float | None = None,
                   eval_seconds: float | None = None, resume_from: str | Path | None = None,
                   on_evaluation: Callable[[dict[str, Any], Callable[[Path], None], FrontReport], None] | None = None
                   ) -> list[dict]:
    """Train `name` for exactly `total_steps` environment steps (or until `seconds` of training wall-clock are
    spent); every `eval_every` steps (or every `eval_seconds` of training) and at the end, evaluate by DESIGN §4
    and append a row {"step", "wall_s" (training wall-clock so far, evaluation time EXCLUDED), "updates" (gradient
    updates so far), "greedy_hypervolume", "greedy_eum", "greedy_eu_max", "greedy_sparsity"}. Writes
    out/metrics.csv and out/metrics.jsonl (same rows), out/front.csv of the final evaluation; returns the rows.
    ``on_final`` receives the final evaluation's report (full precision, unlike the CSV).

    ``on_evaluation(row, save, front)`` is called after each evaluation, with its greedy front; ``save(path)``
    writes the run's whole training state there (:mod:`uav_morl.references.baseline_state`). ``resume_from``
    continues a run from such a file: the agent, its replay buffer, its counters and generators come back, and the
    library's ``train()`` is entered again for the steps left (a new episode, and for GPI-LS a new iteration; see
    :mod:`uav_morl.references.baseline_state`)."""
    from uav_morl.references import baseline_state

    if name not in ALGORITHMS:
        raise ValueError(f"unknown baseline {name!r}: choose one of {', '.join(ALGORITHMS)}")
    for parameter, value in (("total_steps", total_steps), ("eval_every", eval_every),
                             ("eval_placements", eval_placements)):
        if (value is not None or parameter != "eval_every") and (
                isinstance(value, bool) or not isinstance(value, int) or value <= 0):
            raise ValueError(f"{parameter} must be a positive int, got {value!r}")
    pacing = Pacing(total_steps, eval_every=eval_every, seconds=seconds, eval_seconds=eval_seconds)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < EVAL_SEED_BASE - 1:
        raise ValueError(f"seed must be an int in 0..{EVAL_SEED_BASE - 2} (the training environments use seed and "
                         f"seed + 1, below the evaluation seeds), got {seed!r}")
    library = _import_library()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    label = LABELS[name]

    library["seed_everything"](seed)
    env = StepCounter(HarvestEnv(world=world), budget=total_steps)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    selection_env = None
    if name == "envelope":
        agent = library["Envelope"](env, log=False, seed=seed, device="cpu")
    elif name == "gpi-ls":
        agent = library["GPILS"](env, log=False, seed=seed, device="cpu")
    else:
        with contextlib.redirect_stdout(io.StringIO()):               # it prints its weights and neighbourhoods
            agent = library["MORLD"](env, policy_name="MOSACDiscrete", log=False, seed=seed, device="cpu")
    if name != "envelope":                    # GPI-LS's weight selection and MORL/D's member evaluations fly here
        selection_env = StepCounter(HarvestEnv(world=world))
        selection_env.reset(seed=seed + 1)
    optimizers = [p.wrapped.q_optimizer for p in agent.population] if name == "morld" else [agent.q_optim]
    updates = UpdateCounter(*optimizers)
    extra: dict[str, Any] = {"rows": [], "wall_s": 0.0, "steps": 0, "updates": 0, "selection_steps": 0}
    if resume_from is not None:
        extra = baseline_state.load(resume_from, agent)
        # the environments continue from seeds of their own, drawn from the run's seed and its step count
        resumed = np.random.SeedSequence([seed, extra["steps"]]).generate_state(2)
        env.reset(seed=int(resumed[0]))
        if selection_env is not None:
            selection_env.reset(seed=int(resumed[1]))
            selection_env.count = extra["selection_steps"]
        env.count, updates.count = extra["steps"], extra["updates"]
    bar = tqdm(total=total_steps, initial=env.count, desc=label, unit="step", disable=not show_progress,
               dynamic_ncols=True)
    evaluations = EvaluationLog(label, world, agent, eval_placements, out, lambda: updates.count, log, bar,
                                None if selection_env is None else (lambda: selection_env.count),
                                rows=extra["rows"], wall_s=extra["wall_s"])

    # GPI-LS counts a step before flying it: a save before step n + 1 finds its counter at n + 1 already
    ahead = 1 if name == "gpi-ls" else 0

    def save(path: Path) -> None:
        agent.global_step -= ahead
        try:
            baseline_state.save(path, agent, {"rows": evaluations.rows, "wall_s": evaluations.rows[-1]["wall_s"],
                                              "steps": env.count, "updates": updates.count,
                                              "selection_steps": selection_env.count if selection_env else 0})
        finally:
            agent.global_step += ahead

    if on_evaluation is not None:
        evaluations.on_evaluation = lambda row: on_evaluation(row, save, evaluations.report)
    env.bar = bar
    env.checkpoint = evaluations
    env.due = lambda step: pacing.due(step, evaluations.train_s(), *evaluations.last())
    env.spent = lambda: pacing.spent(env.count, evaluations.train_s())
    log(f"{label}: morl-baselines defaults, seed {seed}, {pacing.describe()} on {eval_placements} held-out "
        f"placement(s)" + (f", resumed at step {env.count:,}" if resume_from is not None else ""))
    left = total_steps - env.count
    try:
        if left > 0 and not env.spent():
            if name == "envelope":
                agent.train(total_timesteps=left, reset_num_timesteps=False)
            elif name == "morld":
                with contextlib.redirect_stdout(io.StringIO()):       # its progress prints, a line a member turn
                    agent.train(total_timesteps=agent.global_step + left, eval_env=selection_env,
                                ref_point=REFERENCE_POINT, checkpoints=False)
            else:
                per_iteration = inspect.signature(agent.train).parameters["timesteps_per_iter"].default
                iterations = -(-left // per_iteration)
                agent.train(total_timesteps=iterations * per_iteration, eval_env=selection_env,
                            ref_point=REFERENCE_POINT, checkpoints=False)
    except BudgetSpent:
        pass
    if env.count != total_steps and not env.spent():
        raise RuntimeError(f"{label} stopped after {env.count} of {total_steps} environment steps")
    if not evaluations.rows or evaluations.rows[-1]["step"] != env.count:
        evaluations(env.count)
    else:           # resumed from the checkpoint of its final evaluation: its front again, no new row
        evaluations.report = evaluate_preference_policy(world, greedy_policy(agent), label, eval_placements)
    bar.close()
    write_front_csv(out / "front.csv", [evaluations.report])
    if on_final is not None:
        on_final(evaluations.report)
    log(f"{label}: wrote {out / 'metrics.csv'}, {out / 'metrics.jsonl'}, {out / 'front.csv'}")
    return evaluations.rows


def _import_library() -> dict[str, Any]:
    """The morl-baselines classes and seeding helper, imported with wandb switched off."""
    os.environ["WANDB_MODE"] = "disabled"
    try:
        from morl_baselines.common.evaluation import seed_everything
        from morl_baselines.multi_policy.envelope.envelope import Envelope
        from morl_baselines.multi_policy.gpi_pd.gpi_pd import GPILS
    except ImportError as err:
        raise ImportError(f"the baselines need morl-baselines: {INSTALL_HINT} ({err})") from err
    from morl_baselines.multi_policy.morld.morld import MORLD
    return {"seed_everything": seed_everything, "Envelope": Envelope, "GPILS": GPILS, "MORLD": MORLD}
