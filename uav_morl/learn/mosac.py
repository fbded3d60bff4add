"""MOSAC: the preference-conditioned, discrete, multi-objective Soft Actor-Critic (paper Sec. III-C/D, Alg. 1).

The four equations the learner is made of are the four functions below, named after the paper:

* :func:`soft_target` — the critic target y(s, a, w), eq. (20);
* :func:`critic_loss` — J_Q(θ), eq. (19);
* :func:`actor_loss` — J_π(φ), eq. (22);
* :func:`alpha_loss` — J(α), eq. (24).

Not in the paper, off by default (on in the shipped config): :func:`self_imitation_losses`, self-imitation
learning (Oh et al., ICML 2018) in the preference-conditioned soft setting — the actor imitates, and the critic is
bounded below by, the decisions of past missions whose scalarised return w·G beat the critics' value (see the
function).

Choices the paper leaves open, and why:

* **Twin critics in the multi-objective sense.** The paper trains two critics (Alg. 1 step 15) but writes eq.
  (20) with one target. Per action we take the vector of the target critic whose *scalarised* value w·Q̄ is
  lower: the usual clipped double-Q, applied where the actor's decision is made, without mixing the two
  critics' objectives.
* **Masked policy.** Invalid actions get logit −1e9, so π(a) = 0 exactly and π·log π = 0.
* **Target entropy per state.** A state with n valid actions cannot exceed entropy log n, so the target is the
  configured fraction of log n (H0 = fraction · H_max with H_max = log |A| when all actions are valid). A fixed
  target above log n would drive α up without bound near the end of every mission, where the safety
  controller leaves one or two moves.
* **Heated-up softmax π^τ for behaviour only.** The environment is sampled from softmax(l/τ) (Alg. 1 step 8);
  the losses use π = softmax(l) (τ = 1), which is the policy that is learned and deployed.
* **One critic pass.** The actor's loss uses the critics' values computed for the critic loss in the same
  update (detached), as in the simultaneous-update form of SAC: two critic forward passes saved per update.
* The Polyak rate (``polyak``) and the softmax temperature (``temperature``) are separate names; the paper
  calls both τ.
* **bf16 matrix products** (``precision: bfloat16``; ``auto``, the default, chooses it only on a CPU with bf16
  units where a probe shows it faster: :mod:`uav_morl.learn.arithmetic`): the networks' forward passes run under
  CPU autocast, so their matrix products and those products' gradients are bf16 (AMX / AVX-512 BF16), while the
  weights, the Adam state, the networks' outputs and every loss above stay float32. Acting (:meth:`Mosac.act`) and
  the deployed policy run float32.
* **One backward pass.** The three losses share no parameters, so :meth:`Mosac.update` back-propagates their sum
  once; optionally (``compile_losses``) the forward passes and losses are one ``torch.compile`` graph.
* **An averaged actor for deployment** (``actor_average``, off by default): a Polyak average φ̄ of the actor's
  weights over its last ≈ 1/ρ̄ updates, which is what evaluation and the checkpoints use. The held-out data end
  of single checkpoints swings by ±2–3 points between evaluations 20K steps apart; the average damps that
  swing without touching the training (the online actor still acts and learns).
* **Devices read nearest first** (``device_order: nearest``, the shipped config): the networks sort the device
  blocks before their first layer (:func:`uav_morl.learn.networks.nearest_first`), so they are exactly invariant
  to the devices' numbering, as the MDP is; the observation keeps its fixed order.
"""

import contextlib
import copy
import math
from dataclasses import dataclass, field

import torch
from torch import nn

from uav_morl.learn import arithmetic
from uav_morl.learn.arithmetic import PRECISIONS
from uav_morl.learn.networks import Actor, TwinCritic
from uav_morl.learn.replay import Batch

MASKED_LOGIT = -1e9
PROBE_BATCH = 256
"""Transitions per update the precision probe assumes for an agent built on its own (the trainer probes at its
``batch_size``)."""


@dataclass(frozen=True)
class MosacHyperparameters:
    """The agent's hyperparameters (the trainer's live in :class:`uav_morl.learn.config.TrainConfig`)."""

    hidden: list[int] = field(default_factory=lambda: [256, 256])
    """Hidden layer widths of the actor and of each critic (paper: 2 × 256)."""
    gamma: float = 0.99
    """Discount factor (not in the paper)."""
    critic_lr: float = 3e-4
    actor_lr: float = 3e-4
    alpha_lr: float = 3e-4
    polyak: float = 0.005
    """Polyak rate of the target critics (Alg. 1 step 18's τ)."""
    num_preferences: int = 3
    """J, preferences sampled per transition per update (Alg. 1 step 14)."""
    initial_alpha: float = 0.1
    """Initial entropy coefficient α."""
    critic_layer_norm: bool = False
    """Layer normalisation in the critics' hidden layers (not in the paper; see :class:`TwinCritic`); the ``mlp``
    critics only: the set functions' critics have none."""
    device_order: str = "fixed"
    """How the ``mlp`` networks see the devices: ``fixed`` (the observation's order, the paper) or ``nearest``
    (:func:`uav_morl.learn.networks.nearest_first`: exactly invariant to the devices' numbering)."""
    encoder: str = "mlp"
    """The networks: ``mlp`` (the paper's, on the observation's layout), or a set function for any number of
    devices, invariant to their numbering (:mod:`uav_morl.learn.set_encoder`): ``set`` (device tokens, attention and
    pooling) or ``pooled`` (a deep set)."""
    precision: str = "auto"
    """The networks' matrix products in the update: ``float32``, ``bfloat16`` under CPU autocast (weights, optimizer
    state, outputs and losses stay float32; see the module docstring), or ``auto``: bf16 only on a CPU with bf16
    units where a probe shows it faster (:mod:`uav_morl.learn.arithmetic`)."""
    compile_losses: bool = False
    """Run :meth:`Mosac._losses` (the forward passes and eqs. 19–24) through ``torch.compile``: one fused graph
    forward and backward instead of some 300 small operations (the first update pays ≈ 10 s of compilation)."""
    self_imitation: float = 0.0
    """β_π, weight of the self-imitation actor term (0: the paper's MOSAC; see :func:`self_imitation_losses`)."""
    self_imitation_critic: float = 0.0
    """β_Q, weight of the self-imitation lower bound on the critics."""
    actor_average: float = 0.0
    """ρ̄, Polyak rate of an averaged copy of the actor, φ̄ ← φ̄ + ρ̄(φ − φ̄) after every update (0: off, the paper).
    With it, what is evaluated, selected as best and shipped is the averaged actor φ̄; the behaviour policy and
    every loss keep the online actor φ, so training itself is unchanged (see :attr:`Mosac.deployed_actor`)."""

    @property
    def imitates(self) -> bool:
        """Self-imitation is on (either weight positive): updates need the missions' returns-to-go."""
        return self.self_imitation > 0 or self.self_imitation_critic > 0


# ---- the paper's equations ---------------------------------------------------------------------------------
def masked_policy(logits: torch.Tensor, mask: torch.Tensor, temperature: float = 1.0):
    """π^τ(·|s, w) and its log over the valid actions; ``mask`` is boolean (True = valid)."""
    logits = (logits / temperature).masked_fill(~mask, MASKED_LOGIT)
    log_pi = torch.log_softmax(logits, dim=-1)
    return log_pi.exp(), log_pi


def scalarise(q: torch.Tensor, preference: torch.Tensor) -> torch.Tensor:
    """w·Q for critics shaped (..., B, M, A) and preferences (B, M): returns (..., B, A)."""
    return (q * preference.unsqueeze(-1)).sum(dim=-2)


def soft_target(reward: torch.Tensor, not_done: torch.Tensor, next_pi: torch.Tensor, next_log_pi: torch.Tensor,
                target_q: torch.Tensor, preference: torch.Tensor, alpha: torch.Tensor, gamma: float):
    """Eq. (20): y = r + γ·π(s', w)ᵀ[Q̄(s', ·, w) − α·1_M log π(s', w)ᵀ], a vector per row (B, M).

    ``target_q`` holds both target critics (2, B, M, A); per action the one with the lower w·Q̄ is used.
    """
    value = scalarise(target_q, preference)                                     # (2, B, A)
    q_next = torch.where((value[0] <= value[1]).unsqueeze(1), target_q[0], target_q[1])  # (B, M, A)
    soft_value = ((q_next - alpha * next_log_pi.unsqueeze(1)) * next_pi.unsqueeze(1)).sum(dim=-1)
    return reward + gamma * not_done.unsqueeze(1) * soft_value


def critic_loss(q: torch.Tensor, action: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Eq. (19): E ½‖Q_θk(s, a, w) − y(s, a, w)‖², summed over the two critics k."""
    index = action.view(1, -1, 1, 1).expand(q.shape[0], -1, q.shape[2], 1)
    q_taken = q.gather(-1, index).squeeze(-1)                                   # (2, B, M)
    return 0.5 * ((q_taken - y.unsqueeze(0)) ** 2).sum(dim=-1).mean(dim=-1).sum()


def actor_loss(pi: torch.Tensor, log_pi: torch.Tensor, q: torch.Tensor, preference: torch.Tensor,
               alpha: torch.Tensor) -> torch.Tensor:
    """Eq. (22): E π(s, w)ᵀ[α log π(s, w) − Q(s, ·, w)ᵀw], with the lower of the two critics' w·Q."""
    value = scalarise(q, preference).min(dim=0).values                          # (B, A)
    return (pi * (alpha * log_pi - value)).sum(dim=-1).mean()


def alpha_loss(pi: torch.Tensor, log_pi: torch.Tensor, log_alpha: torch.Tensor,
               target_entropy: torch.Tensor) -> torch.Tensor:
    """Eq. (24): E π(s, w)ᵀ[−α(log π(s, w) + H0·1)]; ``target_entropy`` is per row (B,)."""
    gap = (pi * (log_pi + target_entropy.unsqueeze(-1))).sum(dim=-1)
    return -(log_alpha.exp() * gap.detach()).mean()


def self_imitation_losses(q: torch.Tensor, pi: torch.Tensor, log_pi: torch.Tensor, action: torch.Tensor,
                          ret: torch.Tensor, valid: torch.Tensor, preference: torch.Tensor, alpha: torch.Tensor):
    """Self-imitation (Oh et al. 2018), for rows whose mission's discounted vector return-to-go G is known.

    With A⁺ = max(w·G − V(s, w), 0), V(s, w) = π(s, w)ᵀ[min_k w·Q_k(s, ·) − α log π(s, w)] (the soft value,
    held fixed), the actor term is E[−A⁺ log π(a|s, w)] and the critic term E ½ Σ_k max(w·G − w·Q_k(s, a), 0)²:
    a mission that beat the critics' estimate under w is imitated at w, and its return bounds Q from below
    (a return of any policy is below the optimal soft value). Rows with ``valid`` False (a mission cut by the cap,
    or still in flight) contribute 0. ``q`` are the online critics (2, B, M, A) *with* their graph (the critic
    term's gradient flows through them); ``pi``, ``log_pi`` the actor's (B, A), with its graph. Returns
    (actor term, critic term, fraction of rows with A⁺ > 0).
    """
    valid = valid.float()
    g = (ret * preference).sum(dim=-1)                                          # w·G, (B,)
    value = scalarise(q.detach(), preference).min(dim=0).values                 # (B, A)
    v = (pi.detach() * (value - alpha * log_pi.detach())).sum(dim=-1)          # soft V(s, w)
    advantage = (g - v).clamp(min=0) * valid
    log_pi_a = log_pi.gather(-1, action.view(-1, 1)).squeeze(-1)
    actor = -(advantage * log_pi_a).mean()
    index = action.view(1, -1, 1, 1).expand(q.shape[0], -1, q.shape[2], 1)
    q_taken = (q.gather(-1, index).squeeze(-1) * preference.unsqueeze(0)).sum(dim=-1)   # w·Q_k(s, a), (2, B)
    critic = 0.5 * (((g - q_taken).clamp(min=0) * valid) ** 2).sum(dim=0).mean()
    return actor, critic, (advantage > 0).float().mean()


def target_entropy(mask: torch.Tensor, fraction: float | torch.Tensor) -> torch.Tensor:
    """H0 per state: ``fraction`` of the largest entropy its valid actions allow, log(n_valid)."""
    return fraction * torch.log(mask.sum(dim=-1).clamp(min=1).to(torch.float32))


def sample_preferences(count: int, num_objectives: int, generator: torch.Generator) -> torch.Tensor:
    """w ~ D_W, uniform on the simplex (Dirichlet(1)): normalised exponential draws."""
    e = -torch.log(torch.rand(count, num_objectives, generator=generator).clamp_min(1e-12))
    return e / e.sum(dim=1, keepdim=True)


# ---- the agent ---------------------------------------------------------------------------------------------
class Mosac(nn.Module):
    """Actor, twin critics with Polyak targets, α, and their optimizers; :meth:`update` is Alg. 1 steps 13–18."""

    def __init__(self, obs_dim: int, num_actions: int, num_objectives: int = 2,
                 hp: MosacHyperparameters | None = None, seed: int = 0):
        super().__init__()
        self.hp = hp or MosacHyperparameters()
        if self.hp.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.hp.precision!r}")
        self.precision = self.hp.precision                 # the trainer hands over a resolved one
        if self.precision == arithmetic.AUTO:
            rows = PROBE_BATCH * self.hp.num_preferences
            self.precision = arithmetic.choose_precision(arithmetic.AUTO, arithmetic.cpu_flags(), lambda: (
                arithmetic.probe(self.hp, obs_dim, num_actions, num_objectives, rows))).chosen
        if not 0 <= self.hp.actor_average < 1:
            raise ValueError(f"actor_average must lie in [0, 1), got {self.hp.actor_average!r}")
        self.obs_dim, self.num_actions, self.num_objectives = obs_dim, num_actions, num_objectives
        init = torch.Generator().manual_seed(seed)                              # the initial weights: φ, then θ
        self.actor = Actor(obs_dim, num_objectives, num_actions, self.hp.hidden, self.hp.device_order, init,
                           self.hp.encoder)
        self.critic = TwinCritic(obs_dim, num_objectives, num_actions, self.hp.hidden, self.hp.critic_layer_norm,
                                 self.hp.device_order, init, self.hp.encoder)
        self.target_critic = copy.deepcopy(self.critic).requires_grad_(False)   # θ̄ = θ, Alg. 1 step 3
        self.log_alpha = nn.Parameter(torch.tensor(math.log(self.hp.initial_alpha)))
        # fused Adam: one kernel per optimizer step instead of a dozen elementwise passes per tensor
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=self.hp.critic_lr, fused=True)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=self.hp.actor_lr, fused=True)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=self.hp.alpha_lr, fused=True)
        self.generator = torch.Generator().manual_seed(seed)
        self._online = list(self.critic.parameters())
        self._target = list(self.target_critic.parameters())
        if self.hp.actor_average > 0:
            self.average_actor = copy.deepcopy(self.actor).requires_grad_(False)
            self._actor_params = list(self.actor.parameters())
            self._average_params = list(self.average_actor.parameters())
        if self.hp.compile_losses:
            self._losses = torch.compile(self._losses, dynamic=False)

    def autocast(self):
        """The context the update's forward passes run in: bf16 autocast, or nothing (:attr:`precision`, the
        resolved ``hp.precision``)."""
        if self.precision == "bfloat16":
            return torch.autocast("cpu", dtype=torch.bfloat16)
        return contextlib.nullcontext()

    @property
    def deployed_actor(self) -> Actor:
        """The actor that is evaluated and shipped: the averaged φ̄ with ``actor_average`` > 0, else the online φ."""
        return self.average_actor if self.hp.actor_average > 0 else self.actor

    @property
    def alpha(self) -> float:
        return float(self.log_alpha.detach().exp())

    def update(self, batch: Batch, entropy_fraction: float, critics_only: bool = False) -> dict:
        """Alg. 1 steps 13–18: one gradient step on B transitions, each paired with J preferences w ~ D_W.

        With self-imitation on, ``batch`` must carry the missions' returns-to-go (``ReplayBuffer(returns=True)``).
        With ``critics_only`` the critics step (and their targets follow); the actor, its average and α are held.
        """
        if self.hp.imitates and batch.ret is None:
            raise ValueError("self-imitation needs the missions' returns: sample from a ReplayBuffer(returns=True)")
        if not self.hp.imitates:
            batch = batch._replace(ret=None, ret_valid=None)
        j = self.hp.num_preferences
        w = sample_preferences(len(batch.obs) * j, self.num_objectives, self.generator)        # step 14
        total, report = self._losses(batch.repeat(j), w, torch.as_tensor(float(entropy_fraction)))
        # The three losses share no parameters (the actor's sees the critics detached, α's sees π detached, the
        # target is computed without gradients), so one backward pass of their sum gives each network exactly its
        # own loss's gradient; every loss was computed before any step, as in the three-pass form.
        for optimizer in (self.critic_opt, self.actor_opt, self.alpha_opt):
            optimizer.zero_grad(set_to_none=True)
        total.backward()
        stepped = (self.critic_opt,) if critics_only else (self.critic_opt, self.actor_opt, self.alpha_opt)
        for optimizer in stepped:                                                              # steps 15–17
            optimizer.step()
        with torch.no_grad():
            torch._foreach_lerp_(self._target, self._online, self.hp.polyak)                  # step 18
            if self.hp.actor_average > 0 and not critics_only:                                # φ̄ ← φ̄ + ρ̄(φ − φ̄)
                torch._foreach_lerp_(self._average_params, self._actor_params, self.hp.actor_average)
        return report

    def _losses(self, batch: Batch, w: torch.Tensor, entropy_fraction: torch.Tensor):
        """Eqs. (20), (19), (22), (24) on a batch already paired with its preferences ``w``, and the self-imitation
        terms when the batch carries returns: (their sum, a report). With ``compile_losses`` this is the function
        torch.compile turns into one graph (forward and backward)."""
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            with self.autocast():
                next_logits, target_q = self.actor(batch.next_obs, w), self.target_critic(batch.next_obs, w)
            next_pi, next_log_pi = masked_policy(next_logits, batch.next_mask)
            y = soft_target(batch.reward, batch.not_done, next_pi, next_log_pi, target_q, w, alpha,
                            self.hp.gamma)                                                    # eq. (20)
        with self.autocast():
            q, logits = self.critic(batch.obs, w), self.actor(batch.obs, w)
        pi, log_pi = masked_policy(logits, batch.mask)
        loss_q = critic_loss(q, batch.action, y)                                              # eq. (19)
        loss_pi = actor_loss(pi, log_pi, q.detach(), w, alpha)                                # eq. (22)
        loss_alpha = alpha_loss(pi.detach(), log_pi.detach(), self.log_alpha,
                                target_entropy(batch.mask, entropy_fraction))                 # eq. (24)
        entropy = -(pi.detach() * log_pi.detach()).sum(-1).mean()
        report = {"loss_q": loss_q.detach(), "alpha": alpha, "entropy": entropy}
        if batch.ret is not None:                 # self-imitation, the one term beyond the paper that ships
            sil_pi, sil_q, active = self_imitation_losses(q, pi, log_pi, batch.action, batch.ret, batch.ret_valid, w,
                                                          alpha)
            loss_q = loss_q + self.hp.self_imitation_critic * sil_q
            loss_pi = loss_pi + self.hp.self_imitation * sil_pi
            report.update(sil_actor=sil_pi.detach(), sil_critic=sil_q.detach(), sil_active=active)
        report["loss_pi"] = loss_pi.detach()
        return loss_q + loss_pi + loss_alpha, report

    @torch.no_grad()
    def act(self, obs: torch.Tensor, preference: torch.Tensor, mask: torch.Tensor, temperature: float = 1.0,
            greedy: bool = False, generator: torch.Generator | None = None, deployed: bool = False) -> torch.Tensor:
        """Actions for a batch: a ~ π^τ(·|s, w) over the valid actions, or the most likely valid one; by the
        online actor (behaviour), or with ``deployed`` by :attr:`deployed_actor` (evaluation)."""
        logits = (self.deployed_actor if deployed else self.actor)(obs, preference)
        if greedy:
            return logits.masked_fill(~mask, MASKED_LOGIT).argmax(dim=-1)
        pi, _ = masked_policy(logits, mask, temperature)
        return torch.multinomial(pi, 1, generator=generator or self.generator).squeeze(-1)
