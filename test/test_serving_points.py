"""Serving points: the lattice point of best mean SNR to a device, as the planner hovers there and as the networks
read it with ``serving_points: true``."""

import numpy as np
import pytest
import torch

from uav_morl.learn.config import TrainConfig
from uav_morl.learn.mosac import Mosac, MosacHyperparameters
from uav_morl.learn.networks import Actor, ServingOffsets
from uav_morl.learn.policy import MosacPolicy
from uav_morl.learn.trainer import Trainer
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.channel import ChannelParams, path_gain_db, snr_db
from uav_morl.sim.observation import observation_size
from uav_morl.sim.serving import serving_lattice, serving_table

from test_trainer import TINY


def test_serving_lattice_is_the_point_of_best_mean_snr_by_the_channel_functions(world):
    """Against the scalar channel model, point by point: the best mean SNR, ties to the nearest."""
    s = world.scenario
    ch = ChannelParams.from_scenario(s)
    ni, nj = s.lattice_shape
    cells = np.random.default_rng(7).choice(len(world.free_cells), 12, replace=False)
    got = serving_lattice(world, cells, chunk=5)                  # chunks that do not divide the count
    for cell, (i, j) in zip(cells, got):
        dx, dy = world.free_xy[cell]
        best = (-np.inf, np.inf)
        for u in range(ni * nj):
            x, y = (u // nj) * s.step_length, (u % nj) * s.step_length
            d = float(np.sqrt((x - dx) ** 2 + (y - dy) ** 2 + s.altitude ** 2))
            snr = snr_db(path_gain_db(d, bool(world.los[cell, u]), 0.0, ch), ch)
            if snr > best[0] + 1e-9 or (abs(snr - best[0]) <= 1e-9 and d < best[1]):
                best, where = (snr, d), (u // nj, u % nj)
        assert (i, j) == where


def test_serving_table_covers_the_free_cells_only(world):
    table = serving_table(world)
    free = world.free_index >= 0
    assert table.shape == (*world.free_index.shape, 2)
    assert np.isfinite(table[free]).all() and np.isnan(table[~free]).all()
    c = world.scenario.step_length
    assert np.allclose(table[free] % c, 0.0)                                     # lattice points, in metres
    cells = np.array([3, 999, 8000])
    ij = world.free_cells[cells]
    assert np.array_equal(table[ij[:, 0], ij[:, 1]], serving_lattice(world, cells) * c)


def test_serving_offsets_read_each_devices_serving_point_from_the_observation(world):
    """The offset the networks read equals (serving point − UAV)/L from the simulator's own state, device by
    device, mid-mission; the observation's own numbers pass through unchanged."""
    s = world.scenario
    lookup = ServingOffsets.for_world(world)
    batch = HarvestBatch(5, world=world)
    obs, _ = batch.reset(seed=[11, 12, 13, 14, 15])
    rng = np.random.default_rng(0)
    for _ in range(9):
        obs, *_ = batch.step(rng.integers(0, 5, 5))
    out = lookup(torch.from_numpy(obs)).numpy()
    k = s.num_devices
    assert out.shape == (5, 4 + 8 * k)
    blocks = out[:, 4:].reshape(5, k, 8)
    assert np.array_equal(out[:, :4], obs[:, :4])
    assert np.array_equal(blocks[..., :6], obs[:, 4:].reshape(5, k, 6))
    scale = s.length_scale
    for e in range(5):
        uav = batch.state.position[e] * s.step_length
        points = serving_lattice(world, batch.state.device_cell[e]) * s.step_length
        assert np.allclose(blocks[e, :, 6:], (points - uav) / scale, atol=1e-5)


def test_networks_with_serving_points_stay_blind_to_the_devices_numbering(world):
    s = world.scenario
    lookup = ServingOffsets.for_world(world)
    batch = HarvestBatch(3, world=world)
    obs, _ = batch.reset(seed=[5, 6, 7])
    obs = torch.from_numpy(obs)
    k = s.num_devices
    shuffled = torch.cat([obs[:, :4], obs[:, 4:].view(3, k, 6)[:, torch.randperm(k)].flatten(1)], dim=1)
    w = torch.tensor([[1.0, 0.0], [0.5, 0.5], [0.2, 0.8]])
    actor = Actor(obs.shape[1], 2, 5, [16], "nearest", lookup)
    assert actor.net[0].in_features == obs.shape[1] + 2 * k + 2
    assert torch.allclose(actor(obs, w), actor(shuffled, w))
    with pytest.raises(ValueError, match="serving_points needs the city's serving points"):
        Mosac(obs.shape[1], 5, 2, MosacHyperparameters(hidden=[8], serving_points=True))


def test_a_trained_policy_with_serving_points_round_trips_its_map(tmp_path, scenario, world):
    """Training, best.pt and MosacPolicy.load: the loaded actor carries the lookup and gives the trainer's logits."""
    trainer = Trainer(TrainConfig(**TINY, serving_points=True, device_order="nearest"), scenario, tmp_path / "run",
                      world=world)
    trainer.run(show_progress=False)
    policy = MosacPolicy.load(tmp_path / "run" / "best.pt", scenario)
    assert policy.meta["serving_points"] is True
    assert torch.equal(policy.actor.serving.table, trainer.agent.actor.serving.table.nan_to_num(0.0))
    obs, _ = HarvestBatch(2, world=world).reset(seed=[21, 22])
    w = torch.tensor([[1.0, 0.0], [0.3, 0.7]])
    with torch.no_grad():
        expected = trainer.agent.deployed_actor(torch.from_numpy(obs), w)
        assert torch.allclose(policy.actor(torch.from_numpy(obs), w), expected)
    assert observation_size(scenario.num_devices) == obs.shape[1]
