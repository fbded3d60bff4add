"""Each of MOSAC's equations against values computed by hand on tiny tensors."""

import math

import pytest
import torch

from uav_morl.learn.config import TrainConfig
from uav_morl.learn.mosac import (Mosac, MosacHyperparameters, actor_loss, alpha_loss, critic_loss,
                                  masked_policy, sample_preferences, soft_target, target_entropy)
from uav_morl.learn.replay import Batch

F32 = "float32"
"""The agents of these tests compare numbers with float32 references: ``auto`` would take bf16 on a CPU whose probe
finds it faster, a choice that depends on the machine and its load."""


def test_masked_policy_zeroes_invalid_actions():
    logits = torch.tensor([[1.0, 2.0, 3.0]])
    mask = torch.tensor([[True, False, True]])
    pi, log_pi = masked_policy(logits, mask)
    z = math.exp(1) + math.exp(3)
    assert pi[0].tolist() == pytest.approx([math.exp(1) / z, 0.0, math.exp(3) / z])
    assert float((pi * log_pi)[0, 1]) == 0.0
    hot, _ = masked_policy(logits, torch.ones(1, 3, dtype=torch.bool), temperature=2.0)
    z2 = sum(math.exp(v / 2) for v in (1, 2, 3))
    assert hot[0].tolist() == pytest.approx([math.exp(v / 2) / z2 for v in (1, 2, 3)])


def test_soft_target_eq20():
    # one transition, M = 2, |A| = 2; critic 0 is lower on action 0 under w, critic 1 on action 1
    reward = torch.tensor([[0.5, -0.1]])
    w = torch.tensor([[0.5, 0.5]])
    target_q = torch.tensor([[[[1.0, 4.0], [1.0, 0.0]]],      # critic 0: Q(a0) = (1, 1), Q(a1) = (4, 0)
                             [[[2.0, 1.0], [2.0, 1.0]]]])     # critic 1: Q(a0) = (2, 2), Q(a1) = (1, 1)
    pi = torch.tensor([[0.25, 0.75]])
    log_pi = pi.log()
    alpha = torch.tensor(0.2)
    y = soft_target(reward, torch.tensor([1.0]), pi, log_pi, target_q, w, alpha, gamma=0.9)
    # chosen: a0 -> critic 0 (w.Q = 1 < 2): (1, 1); a1 -> critic 1 (w.Q = 1 < 2): (1, 1)
    soft = [0.25 * (1 - 0.2 * math.log(0.25)) + 0.75 * (1 - 0.2 * math.log(0.75))] * 2
    assert y[0].tolist() == pytest.approx([0.5 + 0.9 * soft[0], -0.1 + 0.9 * soft[1]])
    done = soft_target(reward, torch.tensor([0.0]), pi, log_pi, target_q, w, alpha, gamma=0.9)
    assert done[0].tolist() == pytest.approx([0.5, -0.1])


def test_critic_loss_eq19():
    q = torch.zeros(2, 2, 2, 3)
    q[0, 0, :, 1] = torch.tensor([1.0, 2.0])    # critic 0, row 0, action 1
    q[1, 0, :, 1] = torch.tensor([0.0, 0.0])
    q[0, 1, :, 2] = torch.tensor([3.0, 0.0])    # row 1, action 2
    q[1, 1, :, 2] = torch.tensor([1.0, 1.0])
    y = torch.tensor([[1.0, 1.0], [1.0, 1.0]])
    loss = critic_loss(q, torch.tensor([1, 2]), y)
    # critic 0: rows 0.5*(0 + 1) and 0.5*(4 + 1) -> mean 1.5; critic 1: 0.5*(1+1), 0 -> mean 0.5
    assert float(loss) == pytest.approx(1.5 + 0.5)


def test_actor_loss_eq22():
    pi = torch.tensor([[0.5, 0.5]])
    log_pi = pi.log()
    w = torch.tensor([[1.0, 0.0]])
    q = torch.tensor([[[[1.0, 3.0], [9.0, 9.0]]], [[[2.0, 2.0], [0.0, 0.0]]]])   # w.Q: c0 (1, 3), c1 (2, 2)
    alpha = torch.tensor(0.1)
    loss = actor_loss(pi, log_pi, q, w, alpha)
    # min over critics: (1, 2); E_pi[alpha log pi - Q] = 0.5(0.1 ln .5 - 1) + 0.5(0.1 ln .5 - 2)
    assert float(loss) == pytest.approx(0.1 * math.log(0.5) - 1.5)


def test_alpha_loss_eq24_and_its_gradient_sign():
    pi = torch.tensor([[0.5, 0.5]])
    log_pi = pi.log()
    log_alpha = torch.tensor(math.log(0.2), requires_grad=True)
    h0 = torch.tensor([0.3])
    loss = alpha_loss(pi, log_pi, log_alpha, h0)
    assert loss.item() == pytest.approx(-0.2 * (math.log(0.5) + 0.3))
    loss.backward()
    # entropy ln 2 = 0.69 exceeds the target 0.3: descending the gradient lowers alpha
    assert float(log_alpha.grad) > 0


def test_target_entropy_follows_the_valid_actions():
    mask = torch.tensor([[1, 1, 1, 1, 1], [1, 1, 0, 0, 0], [0, 1, 0, 0, 0]], dtype=torch.bool)
    assert target_entropy(mask, 0.6).tolist() == pytest.approx([0.6 * math.log(5), 0.6 * math.log(2), 0.0])


def test_preferences_are_uniform_on_the_simplex():
    w = sample_preferences(20000, 2, torch.Generator().manual_seed(0))
    assert torch.allclose(w.sum(1), torch.ones(20000)) and (w >= 0).all()
    assert float(w[:, 0].mean()) == pytest.approx(0.5, abs=0.01)
    assert float(w[:, 0].var()) == pytest.approx(1 / 12, abs=0.005)     # U(0, 1) on the first coordinate


def test_masked_actions_are_never_sampled():
    agent = Mosac(6, 5, 2, MosacHyperparameters(precision=F32, hidden=[16]), seed=0)
    gen = torch.Generator().manual_seed(1)
    obs = torch.randn(4000, 6)
    w = sample_preferences(4000, 2, gen)
    mask = torch.rand(4000, 5, generator=gen) < 0.5
    mask[:, 3] = True
    for temperature in (1.0, 5.0):
        actions = agent.act(obs, w, mask, temperature=temperature, generator=gen)
        assert mask[torch.arange(4000), actions].all()
    assert mask[torch.arange(4000), agent.act(obs, w, mask, greedy=True)].all()


def test_update_moves_parameters_and_targets_slowly():
    agent = Mosac(6, 5, 2, MosacHyperparameters(precision=F32, hidden=[16], polyak=0.1), seed=0)
    b = 8
    batch = (torch.randn(b, 6), torch.randint(0, 5, (b,)), torch.rand(b, 2), torch.randn(b, 6), torch.ones(b),
             torch.ones(b, 5, dtype=torch.bool), torch.ones(b, 5, dtype=torch.bool))
    before = [p.clone() for p in agent.critic.parameters()]
    target_before = [p.clone() for p in agent.target_critic.parameters()]
    out = agent.update(Batch(*batch), entropy_fraction=0.5)
    assert {"loss_q", "loss_pi", "alpha", "entropy"} <= set(out)
    for p0, p, t0, t in zip(before, agent.critic.parameters(), target_before, agent.target_critic.parameters()):
        assert not torch.equal(p0, p)
        assert torch.allclose(t, t0 + 0.1 * (p - t0))           # Polyak: θ̄ ← θ̄ + ρ(θ − θ̄)


def test_averaged_actor_is_a_polyak_average_that_leaves_training_unchanged():
    b = 8
    batch = (torch.randn(b, 6), torch.randint(0, 5, (b,)), torch.rand(b, 2), torch.randn(b, 6), torch.ones(b),
             torch.ones(b, 5, dtype=torch.bool), torch.ones(b, 5, dtype=torch.bool))
    plain = Mosac(6, 5, 2, MosacHyperparameters(precision=F32, hidden=[16]), seed=0)
    averaged = Mosac(6, 5, 2, MosacHyperparameters(precision=F32, hidden=[16], actor_average=0.25), seed=0)
    assert plain.deployed_actor is plain.actor and not hasattr(plain, "average_actor")
    expected = [p.clone() for p in averaged.actor.parameters()]        # φ̄₀ = φ₀
    for _ in range(3):
        plain.update(Batch(*batch), entropy_fraction=0.5)
        averaged.update(Batch(*batch), entropy_fraction=0.5)
        expected = [e + 0.25 * (p - e) for e, p in zip(expected, averaged.actor.parameters())]
    for p, q in zip(plain.actor.parameters(), averaged.actor.parameters()):     # the online actor learns the same
        assert torch.equal(p, q)
    for e, a in zip(expected, averaged.deployed_actor.parameters()):
        assert torch.allclose(e, a, atol=1e-7)
    assert not any(a.requires_grad for a in averaged.average_actor.parameters())
    obs, w, mask = torch.randn(64, 6), torch.rand(64, 2), torch.ones(64, 5, dtype=torch.bool)
    online = averaged.act(obs, w, mask, greedy=True)
    deployed = averaged.act(obs, w, mask, greedy=True, deployed=True)
    assert torch.equal(online, plain.act(obs, w, mask, greedy=True))
    assert torch.equal(deployed, averaged.average_actor(obs, w).argmax(dim=-1))
    with pytest.raises(ValueError, match="actor_average must lie in \\[0, 1\\), got 1.5"):
        Mosac(6, 5, 2, MosacHyperparameters(precision=F32, hidden=[16], actor_average=1.5))


def test_schedules():
    cfg = TrainConfig(temperature_start=5.0, temperature_end=1.5, temperature_decay_steps=100_000,
                      entropy_start=0.6, entropy_end=0.3, entropy_decay_steps=200_000)
    assert cfg.temperature(0) == 5.0 and cfg.temperature(50_000) == pytest.approx(3.25)
    assert cfg.temperature(100_000) == 1.5 and cfg.temperature(400_000) == 1.5
    assert cfg.entropy_fraction(0) == 0.6 and cfg.entropy_fraction(100_000) == pytest.approx(0.45)
    assert cfg.entropy_fraction(10**7) == pytest.approx(0.3)


def test_self_imitation_losses_by_hand():
    from uav_morl.learn.mosac import self_imitation_losses
    # two rows, M = 2, |A| = 2, w = (1, 0): the scalarised value is the first objective
    w = torch.tensor([[1.0, 0.0], [1.0, 0.0]])
    q = torch.zeros(2, 2, 2, 2, requires_grad=True)
    with torch.no_grad():
        q[0, 0, 0] = torch.tensor([1.0, 2.0])   # row 0: critic 0 w·Q = (1, 2), critic 1 (3, 0)
        q[1, 0, 0] = torch.tensor([3.0, 0.0])
        q[0, 1, 0] = torch.tensor([5.0, 5.0])   # row 1: both critics (5, 5)
        q[1, 1, 0] = torch.tensor([5.0, 5.0])
    pi = torch.tensor([[0.5, 0.5], [0.5, 0.5]])
    log_pi = pi.log().requires_grad_(True)
    alpha = torch.tensor(0.1)
    ret = torch.tensor([[4.0, -7.0], [4.0, 0.0]])   # w·G = 4 on both rows
    action = torch.tensor([1, 0])
    actor, critic, active = self_imitation_losses(q, pi, log_pi, action, ret, torch.tensor([True, True]), w, alpha)
    # row 0: min over critics (1, 0); V = 0.5(1 − 0.1 ln .5) + 0.5(0 − 0.1 ln .5) = 0.5 − 0.1 ln .5
    v0 = 0.5 - 0.1 * math.log(0.5)
    # row 1: V = 5 − 0.1 ln .5 > 4 → no advantage
    assert float(actor.detach()) == pytest.approx(-(4 - v0) * math.log(0.5) / 2)
    assert float(active) == pytest.approx(0.5)
    # critic term: row 0, action 1: w·Q = (2, 0) → ½(2² + 4²); row 1: w·Q = 5 ≥ 4 → 0; mean over the 2 rows
    assert float(critic.detach()) == pytest.approx(0.5 * (4 + 16) / 2)
    critic.backward()
    assert q.grad[0, 0, 0, 1] == pytest.approx(-2 / 2) and q.grad[1, 0, 0, 1] == pytest.approx(-4 / 2)
    assert float(q.grad[:, 1].abs().sum()) == 0.0            # row 1 is bounded already
    assert float(q.grad[:, :, 1].abs().sum()) == 0.0         # w = (1, 0): the energy head gets no bound
    # an invalid row (its mission was cut) contributes nothing
    actor2, critic2, _ = self_imitation_losses(q, pi, log_pi, action, ret, torch.tensor([False, True]), w, alpha)
    assert float(actor2.detach()) == 0.0 and float(critic2.detach()) == 0.0


def test_self_imitation_update_needs_returns_and_reports_its_terms():
    hp = MosacHyperparameters(precision=F32, hidden=[8], self_imitation=1.0, self_imitation_critic=0.01)
    agent = Mosac(3, 5, 2, hp, seed=0)
    b = 4
    batch = (torch.randn(b, 3), torch.zeros(b, dtype=torch.int64), torch.rand(b, 2), torch.randn(b, 3),
             torch.ones(b), torch.ones(b, 5, dtype=torch.bool), torch.ones(b, 5, dtype=torch.bool))
    with pytest.raises(ValueError, match="returns"):
        agent.update(Batch(*batch), 0.3)
    before = [p.detach().clone() for p in agent.actor.parameters()]
    out = agent.update(Batch(*batch, torch.full((b, 2), 50.0), torch.ones(b, dtype=torch.bool)), 0.3)
    assert float(out["sil_active"]) == 1.0 and float(out["sil_actor"]) > 0 and float(out["sil_critic"]) > 0
    assert any(not torch.equal(a, p) for a, p in zip(before, agent.actor.parameters()))
    # with every return invalid the imitation terms vanish
    out = agent.update(Batch(*batch, torch.full((b, 2), 50.0), torch.zeros(b, dtype=torch.bool)), 0.3)
    assert float(out["sil_active"]) == 0.0 and float(out["sil_critic"]) == 0.0


def test_nearest_first_makes_the_networks_blind_to_the_devices_numbering():
    from uav_morl.learn.networks import Actor, TwinCritic, nearest_first
    torch.manual_seed(0)
    k = 4
    obs = torch.randn(5, 4 + 6 * k)
    obs[:, 4 + 3::6] = torch.rand(5, k) + 0.1          # data left > 0
    obs[0, 4 + 6 * 1 + 3] = 0.0                          # row 0: device 1 is empty
    perm = torch.tensor([2, 0, 3, 1])
    shuffled = torch.cat([obs[:, :4], obs[:, 4:].view(5, k, 6)[:, perm].flatten(1)], dim=1)
    w = torch.rand(5, 2)
    actor, critic = Actor(obs.shape[1], 2, 5, [16], "nearest"), TwinCritic(obs.shape[1], 2, 5, [16], True, "nearest")
    assert torch.allclose(actor(obs, w), actor(shuffled, w)) and torch.allclose(critic(obs, w), critic(shuffled, w))
    fixed = Actor(obs.shape[1], 2, 5, [16], "fixed")
    assert not torch.allclose(fixed(obs, w), fixed(shuffled, w))
    sorted_obs = nearest_first(obs).view(5, -1)[:, 4:].view(5, k, 6)
    full = sorted_obs[0, :-1]                            # row 0: the three devices with data, by distance, then the empty
    assert torch.all(full[1:, 2] >= full[:-1, 2]) and sorted_obs[0, -1, 3] == 0.0
    assert torch.equal(nearest_first(obs)[:, :4], obs[:, :4])
    with pytest.raises(ValueError, match="device_order"):
        Actor(obs.shape[1], 2, 5, [16], "random")


def test_bf16_precision_runs_the_products_in_bf16_and_keeps_the_learner_float32():
    torch.manual_seed(0)
    b = 32
    batch = (torch.randn(b, 10), torch.randint(0, 5, (b,)), torch.rand(b, 2), torch.randn(b, 10), torch.ones(b),
             torch.ones(b, 5, dtype=torch.bool), torch.ones(b, 5, dtype=torch.bool))
    agents = {p: Mosac(10, 5, 2, MosacHyperparameters(hidden=[32, 32], precision=p), seed=3)
              for p in ("float32", "bfloat16")}
    obs, w = batch[0], torch.full((b, 2), 0.5)
    with agents["bfloat16"].autocast():
        q, logits = agents["bfloat16"].critic(obs, w), agents["bfloat16"].actor(obs, w)
        inner = agents["bfloat16"].actor.net[0](torch.cat([obs, w], dim=-1))
    assert inner.dtype == torch.bfloat16                              # the products ran in bf16
    assert q.dtype == logits.dtype == torch.float32                   # what the losses see is float32
    q32 = agents["float32"].critic(obs, w)
    assert torch.allclose(q, q32, atol=0.05) and not torch.equal(q, q32)   # same networks, bf16 rounding
    outs = {p: a.update(Batch(*batch), 0.3) for p, a in agents.items()}
    assert abs(float(outs["bfloat16"]["loss_q"]) - float(outs["float32"]["loss_q"])) < 0.02 * float(
        outs["float32"]["loss_q"])
    for param in agents["bfloat16"].parameters():                    # weights and their Adam state stay float32
        assert param.dtype == torch.float32
    assert all(s["exp_avg"].dtype == torch.float32 for s in agents["bfloat16"].critic_opt.state.values())
    with pytest.raises(ValueError, match="precision must be one of .*'fp8'"):
        Mosac(10, 5, 2, MosacHyperparameters(precision="fp8"))


def _three_pass_update(agent: Mosac, obs, action, reward, next_obs, not_done, mask, next_mask, fraction):
    """Alg. 1 steps 13–18 as three separate backward passes and steps (critic, actor, α), the textbook order."""
    from uav_morl.learn.mosac import sample_preferences, soft_target, masked_policy, target_entropy
    j = agent.hp.num_preferences
    w = sample_preferences(obs.shape[0] * j, 2, agent.generator)
    obs, action, reward, next_obs, not_done, mask, next_mask = (
        t.repeat_interleave(j, dim=0) for t in (obs, action, reward, next_obs, not_done, mask, next_mask))
    alpha = agent.log_alpha.exp().detach()
    with torch.no_grad():
        next_pi, next_log_pi = masked_policy(agent.actor(next_obs, w), next_mask)
        y = soft_target(reward, not_done, next_pi, next_log_pi, agent.target_critic(next_obs, w), w, alpha,
                        agent.hp.gamma)
    q = agent.critic(obs, w)
    pi, log_pi = masked_policy(agent.actor(obs, w), mask)
    agent.critic_opt.zero_grad()
    critic_loss(q, action, y).backward()
    agent.critic_opt.step()
    agent.actor_opt.zero_grad()
    actor_loss(pi, log_pi, q.detach(), w, alpha).backward()
    agent.actor_opt.step()
    agent.alpha_opt.zero_grad()
    alpha_loss(pi.detach(), log_pi.detach(), agent.log_alpha, target_entropy(mask, fraction)).backward()
    agent.alpha_opt.step()
    with torch.no_grad():
        for target, online in zip(agent.target_critic.parameters(), agent.critic.parameters()):
            target.lerp_(online, agent.hp.polyak)


def test_one_backward_of_the_summed_losses_is_the_three_pass_update():
    import copy
    torch.manual_seed(1)
    b = 16
    agent = Mosac(10, 5, 2, MosacHyperparameters(precision=F32, hidden=[32, 32], initial_alpha=0.3), seed=4)
    reference = copy.deepcopy(agent)
    for _ in range(3):
        mask = torch.rand(b, 5) < 0.7
        mask[:, 0] = True
        batch = (torch.randn(b, 10), torch.zeros(b, dtype=torch.int64), torch.rand(b, 2), torch.randn(b, 10),
                 (torch.rand(b) < 0.9).float(), mask, torch.ones(b, 5, dtype=torch.bool))
        agent.update(Batch(*batch), 0.4)
        _three_pass_update(reference, *batch, 0.4)
    for (name, p), q in zip(agent.state_dict().items(), reference.state_dict().values()):
        assert torch.allclose(p, q, rtol=1e-6, atol=1e-7), name
    assert not torch.allclose(agent.log_alpha, torch.tensor(math.log(0.3)))   # α did move


def test_compiled_losses_give_the_update_of_the_eager_ones():
    torch.manual_seed(2)
    b = 16
    batch = (torch.randn(b, 10), torch.randint(0, 5, (b,)), torch.rand(b, 2), torch.randn(b, 10), torch.ones(b),
             torch.ones(b, 5, dtype=torch.bool), torch.ones(b, 5, dtype=torch.bool))
    agents = [Mosac(10, 5, 2, MosacHyperparameters(precision=F32, hidden=[32, 32], compile_losses=c), seed=5)
              for c in (False, True)]
    outs = [a.update(Batch(*batch), 0.3) for a in agents]
    assert outs[0].keys() == outs[1].keys()
    assert math.isclose(float(outs[0]["loss_q"]), float(outs[1]["loss_q"]), rel_tol=1e-5)
    for p, q in zip(agents[0].parameters(), agents[1].parameters()):
        assert torch.allclose(p, q, rtol=1e-5, atol=1e-6)


def test_the_initial_weights_come_from_the_seed_and_global_torch_state_is_left_alone():
    """The networks are initialised from a generator seeded with ``seed`` (nn.Linear's default rule): the same seed
    gives the same weights whatever torch's global generator holds, and building the agent draws nothing from it
    and changes no thread count."""
    torch.manual_seed(123)
    state, threads = torch.random.get_rng_state(), torch.get_num_threads()
    hp = MosacHyperparameters(precision=F32, hidden=[16, 8], critic_layer_norm=True, actor_average=0.1)
    a = Mosac(10, 5, 2, hp, seed=7)
    assert torch.equal(torch.random.get_rng_state(), state) and torch.get_num_threads() == threads
    torch.manual_seed(456)
    b, c = Mosac(10, 5, 2, hp, seed=7), Mosac(10, 5, 2, hp, seed=8)
    for (name, p), q, r in zip(a.state_dict().items(), b.state_dict().values(), c.state_dict().values()):
        assert torch.equal(p, q), name
        if name.endswith("weight") and "norms" not in name:
            assert not torch.equal(p, r), name
    for p, q in zip(a.critic.parameters(), a.target_critic.parameters()):     # θ̄ = θ at the start
        assert torch.equal(p, q)
    # nn.Linear's default rule, from a generator: the weights are the ones torch's own init draws after a global seed
    torch.manual_seed(7)
    reference = torch.nn.Linear(12, 16)
    assert torch.equal(a.actor.net[0].weight, reference.weight) and torch.equal(a.actor.net[0].bias, reference.bias)
