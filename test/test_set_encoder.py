"""The set encoder (uav_morl.learn.set_encoder): invariant to the devices' numbering, for any number of devices,
absent devices ignored, weights drawn from the generator handed in."""

import torch

from uav_morl.learn.set_encoder import SetEncoder


def observations(batch: int, k: int, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(batch, 4 + 6 * k, generator=g), torch.rand(batch, 2, generator=g)


def permuted(obs: torch.Tensor, order: torch.Tensor) -> torch.Tensor:
    k = (obs.shape[-1] - 4) // 6
    devices = obs[:, 4:].view(len(obs), k, 6)[:, order]
    return torch.cat([obs[:, :4], devices.flatten(1)], dim=1)


def test_renumbering_the_devices_changes_nothing_for_every_k():
    net = SetEncoder(2, 10, [32], width=16, heads=4, layers=2)
    for k in (1, 3, 6, 9, 16):
        obs, w = observations(64, k, seed=k)
        reference = net(obs, w)
        for seed in range(3):
            order = torch.randperm(k, generator=torch.Generator().manual_seed(seed))
            assert torch.allclose(net(permuted(obs, order), w), reference, atol=1e-5), (k, order)
        assert reference.shape == (64, 10)


def test_the_output_depends_on_the_devices_and_on_the_preference():
    net = SetEncoder(2, 5, [32], width=16)
    obs, w = observations(8, 6)
    changed = obs.clone()
    changed[:, 4 + 6 * 2 + 3] += 1.0                 # one device's buffer
    assert not torch.allclose(net(changed, w), net(obs, w))
    assert not torch.allclose(net(obs, w.flip(-1)), net(obs, w))


def test_absent_devices_are_as_if_the_mission_had_fewer():
    net = SetEncoder(2, 5, [32], width=16)
    obs, w = observations(8, 4, seed=1)
    padding = torch.rand(8, 6 * 3) * 100.0           # three more device blocks, any content, marked absent
    padded = torch.cat([obs, padding], dim=1)
    present = torch.tensor([True] * 4 + [False] * 3).expand(8, 7)
    assert torch.allclose(net(padded, w, present), net(obs, w), atol=1e-5)
    none = torch.zeros(8, 7, dtype=torch.bool)        # no device at all: finite
    assert torch.isfinite(net(padded, w, none)).all()


def test_weights_come_from_the_generator_handed_in():
    a = SetEncoder(2, 5, [32], width=16, generator=torch.Generator().manual_seed(3))
    torch.manual_seed(123)
    b = SetEncoder(2, 5, [32], width=16, generator=torch.Generator().manual_seed(3))
    c = SetEncoder(2, 5, [32], width=16, generator=torch.Generator().manual_seed(4))
    pa, pb, pc = (torch.cat([p.flatten() for p in n.parameters()]) for n in (a, b, c))
    assert torch.equal(pa, pb) and not torch.equal(pa, pc)


def test_the_actor_and_the_critics_with_the_set_encoder_ignore_the_numbering():
    from uav_morl.learn.networks import Actor, TwinCritic

    actor = Actor(4 + 6 * 6, 2, 5, [32], encoder="set")
    critic = TwinCritic(4 + 6 * 6, 2, 5, [32], encoder="set")
    obs, w = observations(16, 6, seed=5)
    order = torch.tensor([3, 0, 5, 1, 4, 2])
    assert torch.allclose(actor(permuted(obs, order), w), actor(obs, w), atol=1e-5)
    q = critic(obs, w)
    assert q.shape == (2, 16, 2, 5) and torch.allclose(critic(permuted(obs, order), w), q, atol=1e-5)
    assert not torch.allclose(q[0], q[1])                   # two critics, two sets of weights


def test_a_run_with_the_set_encoder_trains_saves_and_serves_its_policy(tmp_path, scenario, world, tiny_config):
    import numpy as np

    from uav_morl.drivers.training import trainer_for
    from uav_morl.learn.policy import MosacPolicy

    trainer = trainer_for(tiny_config(encoder="set", total_steps=200, eval_every=200), scenario, tmp_path,
                          resume=False, world=world)
    trainer.run(show_progress=False)
    policy = MosacPolicy.load(tmp_path / "policy.pt", scenario)
    assert policy.actor.encoder == "set" and policy.meta["encoder"] == "set"
    obs = trainer.obs.astype(np.float32)
    actions = policy.act_batch(obs, trainer.mask, np.full((len(obs), 2), 0.5, np.float32))
    assert actions.shape == (len(obs),) and all(trainer.mask[np.arange(len(obs)), actions])

    from uav_morl.learn.onnx_export import export_onnx
    exported = export_onnx(tmp_path / "policy.pt", tmp_path / "policy.onnx", world, samples=500)
    assert exported.agreement.greedy_same == exported.agreement.samples == 500


def test_the_pooled_device_set_function_is_invariant_and_ignores_absent_devices():
    from uav_morl.learn.set_encoder import PooledDevices

    net = PooledDevices(2, 5, [32], width=16)
    for k in (1, 6, 16):
        obs, w = observations(32, k, seed=k)
        order = torch.randperm(k, generator=torch.Generator().manual_seed(k))
        assert torch.allclose(net(permuted(obs, order), w), net(obs, w), atol=1e-5)
    obs, w = observations(8, 4, seed=2)
    padded = torch.cat([obs, torch.rand(8, 6 * 2) * 50.0], dim=1)
    present = torch.tensor([True] * 4 + [False] * 2).expand(8, 6)
    assert torch.allclose(net(padded, w, present), net(obs, w), atol=1e-5)


def test_the_pooled_set_function_over_present_devices_only_equals_the_padded_one_with_its_gradients(monkeypatch):
    """Training pools φ over the present devices only (gathered); an export traces φ over every slot. Same values
    and the same gradients, with rows of every K from 0 to 16 (0: the pools are 0)."""
    from uav_morl.learn.set_encoder import PooledDevices

    net = PooledDevices(2, 5, [32], width=16, generator=torch.Generator().manual_seed(3))
    obs, w = observations(40, 16, seed=5)
    present = torch.arange(16)[None, :] < torch.arange(40)[:, None] % 17       # K = 0, 1, …, 16, 0, 1, …
    obs[:, 4:].view(40, 16, 6)[~present] = 0.0
    out = {}
    for path in ("_pools_of_present", "_pools_padded"):
        net.zero_grad()
        first = net.phi[0]
        shared = torch.nn.functional.linear(torch.cat([obs[:, :4], w], -1), first.weight[:, 6:], first.bias)
        peak, mean = getattr(net, path)(obs[:, 4:].view(40, 16, 6), shared, present)
        (peak.square().sum() + mean.sum()).backward()
        out[path] = (peak.detach(), mean.detach(), [p.grad.clone() for p in net.phi.parameters()])
    (pk, mk, gk), (pp, mp, gp) = out.values()
    assert torch.allclose(pk, pp, atol=1e-6) and torch.allclose(mk, mp, atol=1e-6)
    assert all(torch.allclose(a, b, atol=1e-5) for a, b in zip(gk, gp))
    assert pk[present.sum(-1) == 0].abs().max() == 0 and pk.abs().max() > 0
    calls = []
    for path in ("_pools_of_present", "_pools_padded"):
        monkeypatch.setattr(PooledDevices, path, lambda self, *a, _f=getattr(PooledDevices, path), _p=path:
                            calls.append(_p) or _f(self, *a))
    y = net(obs, w)                                                     # training's forward: the gathered path
    monkeypatch.setattr(torch.onnx, "is_in_onnx_export", lambda: True)
    exported = net(obs, w)                                              # an export's: every slot
    assert calls == ["_pools_of_present", "_pools_padded"] and torch.allclose(exported, y, atol=1e-5)


def test_the_family_batchs_zero_blocks_are_read_as_absent_devices_by_both_set_functions():
    from pathlib import Path

    from uav_morl.learn.networks import Actor
    from uav_morl.sim.batch import HarvestBatch
    from uav_morl.sim.family import Family

    family = Family.load(Path(__file__).resolve().parent.parent / "params" / "family.yaml")
    batch = HarvestBatch(32, family=family)
    obs, _ = batch.reset(seed=4)
    ks = batch.rows.devices
    assert ks.min() < 16
    w = torch.rand(32, 2, generator=torch.Generator().manual_seed(0))
    for encoder in ("set", "pooled"):
        actor = Actor(4 + 6 * 16, 2, 5, [32], encoder=encoder)
        padded = actor(torch.from_numpy(obs), w)
        for e in range(32):                       # each row as its mission's own observation, of K blocks
            own = torch.from_numpy(obs[e:e + 1, :4 + 6 * int(ks[e])])
            assert torch.allclose(actor(own, w[e:e + 1]), padded[e:e + 1], atol=1e-5), (encoder, e, ks[e])
