"""MOSAC: the preference-conditioned, discrete, multi-objective Soft Actor-Critic (paper Sec. III-C/D, Alg. 1).

The four equations the learner is made of are the four functions below, named after the paper:

* :func:`soft_target` — the critic target y(s, a, w), eq. (20);
* :func:`critic_loss` — J_Q(θ), eq. (19);
* :func:`actor_loss` — J_π(φ), eq. (22);
* :func:`alpha_loss` — J(α), eq. (24).

Not in the paper, off by default: :func:`self_imitation_losses`, self-imitation learning (Oh et al., ICML 2018)
in the preference-conditioned soft setting — the actor imitates, and the critic is bounded below by, the
decisions of past missions whose scalarised return w·G beat the critics' value (see the function); and
:func:`demonstration_loss`, behaviour cloning of the planner's tours at the preferences they were planned for
(or :func:`demonstration_margin_loss`, the same demonstrations by a margin in the actor's logits).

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
* **bf16 matrix products** (``precision: bfloat16``, off by default): the networks' forward passes run under
  CPU autocast, so their matrix products and those products' gradients are bf16 (AMX / AVX-512 BF16 where the CPU
  has them), while the weights, the Adam state, the networks' outputs and every loss above stay float32.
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

from uav_morl.learn.networks import Actor, ServingOffsets, TwinCritic

MASKED_LOGIT = -1e9
PRECISIONS = ("float32", "bfloat16")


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
    """Layer normalisation in the critics' hidden layers (not in the paper; see :class:`TwinCritic`)."""
    device_order: str = "fixed"
    """How the networks see the devices: ``fixed`` (the observation's order, the paper) or ``nearest``
    (:func:`uav_morl.learn.networks.nearest_first`: exactly invariant to the devices' numbering)."""
    precision: str = "float32"
    """The networks' matrix products: ``float32``, or ``bfloat16`` under CPU autocast (weights, optimizer state,
    outputs and losses stay float32; see the module docstring)."""
    compile_losses: bool = False
    """Run :meth:`Mosac._losses` (the forward passes and eqs. 19–24) through ``torch.compile``: one fused graph
    forward and backward instead of some 300 small operations (the first update pays ≈ 10 s of compilation)."""
    self_imitation: float = 0.0
    """β_π, weight of the self-imitation actor term (0: the paper's MOSAC; see :func:`self_imitation_losses`)."""
    self_imitation_critic: float = 0.0
    """β_Q, weight of the self-imitation lower bound on the critics."""
    self_imitation_own_preference: bool = False
    """Self-imitation also at each row's own mission preference w_m (the one its mission was flown for), not only
    at the J sampled ones: B more rows for the self-imitation terms (eqs. 19–24 still see the J sampled
    preferences only). A tour planned for w_m is a demonstration for w_m; at sampled preferences it beats the
    critics' value only by chance, and seldom near the simplex's corners, where J uniform draws seldom fall."""

    entropy_backup: bool = True
    """Eq. (20) as the paper writes it: the critics' target adds −α log π(s') for every slot still to fly, so Q is
    the *soft* value. False: the target bootstraps π(s')ᵀQ̄(s') alone, so Q is the value of the returns themselves
    and α log π acts in the actor's loss (eq. 22) only; self-imitation then compares w·G with that value
    (π(s)ᵀQ(s)). Not in the paper. Why: at w = (1, 0) a soft value grows with every slot a mission lasts — the
    entropy bonus pays for hovering, which the data objective does not charge for — and self-imitation compares a
    demonstration's plain return with a value that includes the bonus. Session 12, seeds 3 and 4: no better than the
    paper's target over 75 placements (README)."""
    serving_points: bool = False
    """Actor and critics also read, per device, the offset from the UAV to the device's serving point, looked up in
    the city map (:class:`uav_morl.learn.networks.ServingOffsets`; not in the paper: the paper's agent knows where
    the devices are but not where it would see them in LoS). The agent then needs ``serving``. Session 12, seeds 3
    and 4: less idling near devices, the data end level (README)."""
    demonstration: float = 0.0
    """β_D, weight of behaviour cloning of the planner's demonstrations (0: off): E[−log π(a|s, w_m)] over the
    own-preference rows whose return is valid — with ``self_imitation_source: planned``, the rows of missions flown
    by the planner's tour, each at the preference w_m it was planned for. Unlike the self-imitation actor term it
    does not wait for a demonstration to beat the critics' value (see :func:`demonstration_loss`); needs
    ``self_imitation_own_preference``."""
    demonstration_margin: float = 0.0
    """m, with β_D > 0: 0 clones by −log π (:func:`demonstration_loss`); m > 0 makes the demonstration term the
    large-margin loss of DQfD (Hester et al., AAAI 2018) on the actor's logits instead,
    max_b [l_b + m·1(b ≠ a)] − l_a (:func:`demonstration_margin_loss`). It is 0 once the demonstrated action's logit
    leads every other valid one by m, so it makes the greedy choice the planner's without sharpening π beyond
    that; −log π keeps sharpening, and α rises to hold the entropy target (session 10). Session 12: α rose all the
    same (README)."""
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


def demonstration_loss(log_pi: torch.Tensor, action: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Behaviour cloning, E[−log π(a|s, w)] over the rows with ``valid`` True (0 when there are none).

    For the planner's tours at their own preference: the planner knows the placement and the episode's channel, so
    its first decisions (which device first, e.g. one behind p_I before the others on the way) are right where the
    critics cannot yet tell the two ways apart — there w·G need not beat V(s, w), and self-imitation is silent."""
    valid = valid.float()
    log_pi_a = log_pi.gather(-1, action.view(-1, 1)).squeeze(-1)
    return -(valid * log_pi_a).sum() / valid.sum().clamp(min=1.0)


def demonstration_margin_loss(logits: torch.Tensor, mask: torch.Tensor, action: torch.Tensor, valid: torch.Tensor,
                              margin: float) -> torch.Tensor:
    """Large-margin behaviour cloning (DQfD's J_E on the actor's logits l): E[max_b (l_b + m·1(b ≠ a)) − l_a] over
    the rows with ``valid`` True, over the valid actions b only (0 when there are none). A row whose demonstrated
    action a already leads every other valid action by m adds nothing: the greedy policy is pulled to the
    demonstration, π's entropy is left to α."""
    valid = valid.float()
    masked = logits.float().masked_fill(~mask, MASKED_LOGIT)
    l_a = masked.gather(-1, action.view(-1, 1)).squeeze(-1)
    others = torch.ones_like(masked).scatter_(-1, action.view(-1, 1), 0.0)
    hinge = (masked + margin * others).max(dim=-1).values - l_a                  # ≥ 0 (b = a gives 0)
    return (valid * hinge).sum() / valid.sum().clamp(min=1.0)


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
                 hp: MosacHyperparameters | None = None, seed: int = 0, serving: ServingOffsets | None = None):
        super().__init__()
        self.hp = hp or MosacHyperparameters()
        if self.hp.serving_points and serving is None:
            raise ValueError("serving_points needs the city's serving points: pass serving=ServingOffsets.for_world()")
        serving = serving if self.hp.serving_points else None
        if self.hp.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.hp.precision!r}")
        if not 0 <= self.hp.actor_average < 1:
            raise ValueError(f"actor_average must lie in [0, 1), got {self.hp.actor_average!r}")
        self.obs_dim, self.num_actions, self.num_objectives = obs_dim, num_actions, num_objectives
        torch.manual_seed(seed)
        self.actor = Actor(obs_dim, num_objectives, num_actions, self.hp.hidden, self.hp.device_order, serving)
        self.critic = TwinCritic(obs_dim, num_objectives, num_actions, self.hp.hidden, self.hp.critic_layer_norm,
                                 self.hp.device_order, serving)
        self.target_critic = TwinCritic(obs_dim, num_objectives, num_actions, self.hp.hidden,
                                        self.hp.critic_layer_norm, self.hp.device_order, serving)
        self.target_critic.load_state_dict(self.critic.state_dict())            # Alg. 1 step 3
        self.target_critic.requires_grad_(False)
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
        """The context the networks' forward passes run in: bf16 autocast, or nothing (``precision``)."""
        if self.hp.precision == "bfloat16":
            return torch.autocast("cpu", dtype=torch.bfloat16)
        return contextlib.nullcontext()

    @property
    def deployed_actor(self) -> Actor:
        """The actor that is evaluated and shipped: the averaged φ̄ with ``actor_average`` > 0, else the online φ."""
        return self.average_actor if self.hp.actor_average > 0 else self.actor

    @property
    def alpha(self) -> float:
        return float(self.log_alpha.detach().exp())

    def update(self, obs, action, reward, next_obs, not_done, mask, next_mask, entropy_fraction: float,
               ret: torch.Tensor | None = None, ret_valid: torch.Tensor | None = None,
               ret_preference: torch.Tensor | None = None) -> dict:
        """One gradient step on a batch of B transitions, each paired with J sampled preferences.

        ``ret``/``ret_valid`` (the missions' vector returns-to-go, :class:`ReplayBuffer` with ``returns``) are
        needed when self-imitation is on, ignored otherwise; ``ret_preference`` (the missions' own preferences,
        ``ReplayBuffer(preferences=True)``) with ``self_imitation_own_preference``.
        """
        j = self.hp.num_preferences
        imitate = self.hp.imitates
        if imitate and ret is None:
            raise ValueError("self-imitation needs the missions' returns: sample from a ReplayBuffer(returns=True)")
        own = None
        if imitate and self.hp.self_imitation_own_preference:
            if ret_preference is None:
                raise ValueError("self-imitation at the missions' own preferences needs them: sample from a "
                                 "ReplayBuffer(returns=True, preferences=True)")
            own = (obs, action, mask, ret, ret_valid, ret_preference)
        if self.hp.demonstration > 0 and own is None:
            raise ValueError("demonstration needs the own-preference rows: set self_imitation_own_preference "
                             "(with self-imitation on)")
        w = sample_preferences(obs.shape[0] * j, self.num_objectives, self.generator)
        obs, action, reward, next_obs, not_done, mask, next_mask = (
            t.repeat_interleave(j, dim=0) for t in (obs, action, reward, next_obs, not_done, mask, next_mask))
        if imitate:
            ret, ret_valid = ret.repeat_interleave(j, dim=0), ret_valid.repeat_interleave(j, dim=0)
        else:
            ret = ret_valid = None
        total, report = self._losses(obs, action, reward, next_obs, not_done, mask, next_mask, w,
                                     torch.as_tensor(float(entropy_fraction)), ret, ret_valid, own)
        # The three losses share no parameters (the actor's sees the critics detached, α's sees π detached, the
        # target is computed without gradients), so one backward pass of their sum gives each network exactly its
        # own loss's gradient; every loss was computed before any step, as in the three-pass form.
        for optimizer in (self.critic_opt, self.actor_opt, self.alpha_opt):
            optimizer.zero_grad(set_to_none=True)
        total.backward()
        for optimizer in (self.critic_opt, self.actor_opt, self.alpha_opt):
            optimizer.step()
        with torch.no_grad():
            torch._foreach_lerp_(self._target, self._online, self.hp.polyak)      # Alg. 1 step 18
            if self.hp.actor_average > 0:                                         # φ̄ ← φ̄ + ρ̄(φ − φ̄)
                torch._foreach_lerp_(self._average_params, self._actor_params, self.hp.actor_average)
        return report

    def _losses(self, obs, action, reward, next_obs, not_done, mask, next_mask, w, entropy_fraction, ret, ret_valid,
                own=None):
        """Eqs. (20), (19), (22), (24) on a batch already paired with its preferences: (their sum, a report).

        ``own``: (obs, action, mask, ret, ret_valid, preference) of the B rows at their missions' own preferences,
        for the self-imitation terms only (``self_imitation_own_preference``); they join the online networks'
        forward pass. With ``compile_losses`` this is the function torch.compile turns into one graph (forward and
        backward)."""
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            with self.autocast():
                next_logits, target_q = self.actor(next_obs, w), self.target_critic(next_obs, w)
            next_pi, next_log_pi = masked_policy(next_logits, next_mask)
            backup = alpha if self.hp.entropy_backup else torch.zeros_like(alpha)      # see entropy_backup
            y = soft_target(reward, not_done, next_pi, next_log_pi, target_q, w, backup, self.hp.gamma)
        rows = obs.shape[0]
        if own is not None:                       # the own-preference rows ride along in one forward pass
            obs_all, w_all = torch.cat([obs, own[0]]), torch.cat([w, own[5]])
        else:
            obs_all, w_all = obs, w
        with self.autocast():
            q_all, logits_all = self.critic(obs_all, w_all), self.actor(obs_all, w_all)
        q, logits = q_all[:, :rows], logits_all[:rows]
        loss_q = critic_loss(q, action, y)
        pi, log_pi = masked_policy(logits, mask)
        loss_pi = actor_loss(pi, log_pi, q.detach(), w, alpha)
        loss_alpha = alpha_loss(pi.detach(), log_pi.detach(), self.log_alpha, target_entropy(mask, entropy_fraction))
        entropy = -(pi.detach() * log_pi.detach()).sum(-1).mean()
        report = {"loss_q": loss_q.detach(), "alpha": alpha, "entropy": entropy}
        if ret is not None:
            if own is None:
                sil_pi, sil_q, active = self_imitation_losses(q, pi, log_pi, action, ret, ret_valid, w, backup)
            else:
                pi_all, log_pi_all = masked_policy(logits_all, torch.cat([mask, own[2]]))
                sil_pi, sil_q, active = self_imitation_losses(
                    q_all, pi_all, log_pi_all, torch.cat([action, own[1]]), torch.cat([ret, own[3]]),
                    torch.cat([ret_valid, own[4]]), w_all, backup)
                if self.hp.demonstration > 0:          # the own-preference rows' actions, cloned where valid
                    if self.hp.demonstration_margin > 0:                   # by a margin in the logits
                        demo = demonstration_margin_loss(logits_all[rows:], own[2], own[1], own[4],
                                                         self.hp.demonstration_margin)
                        report["demo_margin"] = demo.detach()
                    else:                                                  # by −log π
                        demo = demonstration_loss(log_pi_all[rows:], own[1], own[4])
                        report["demo_nll"] = demo.detach()
                    loss_pi = loss_pi + self.hp.demonstration * demo
            report.update(sil_actor=sil_pi.detach(), sil_critic=sil_q.detach(), sil_active=active)
            loss_q = loss_q + self.hp.self_imitation_critic * sil_q
            loss_pi = loss_pi + self.hp.self_imitation * sil_pi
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
