"""Homing (``uav_morl.sim.homing``): once every buffer is empty only the moves toward p_F remain. The narrowed mask
always holds a valid move; a policy held to it spends exactly the shortest route home from where the last buffer
emptied and collects what it collected without; the policy node applies it as the in-process policy does."""

import numpy as np
import pytest

from graph_support import SHIPPED, assert_same_mission, replay
from msg_adapters import topics as tp
from msg_adapters.transition import parse_transition
from uav_morl.drivers.gaps import way_home
from uav_morl.learn.policy import MosacPolicy
from uav_morl.nodes.device_node import Devices
from uav_morl.nodes.params import load_node_params
from uav_morl.nodes.policy_node import PolicyServer
from uav_morl.nodes.scheduler_node import Scheduler
from uav_morl.nodes.sim_node import Simulator
from uav_morl.references.naive import NaivePolicy
from uav_morl.runtime.local import LocalGraph
from uav_morl.sim.env import HarvestEnv
from uav_morl.sim.homing import buffers_empty, homing_mask
from uav_morl.sim.rollout import fly
from uav_morl.sim.uav import DX, DY, EAST, HOVER, NORTH, SOUTH, WEST

DATA_FIRST = (1.0, 0.0)


def observation(dx: float, dy: float, data_left=(0.0, 0.0)) -> np.ndarray:
    """K = 2: the UAV part (b_SC, b, d_x, d_y to p_F), then two device blocks holding ``data_left``."""
    obs = np.zeros(4 + 6 * len(data_left), np.float32)
    obs[:4] = 0.2, 0.5, dx, dy
    for k, left in enumerate(data_left):
        obs[4 + 6 * k: 10 + 6 * k] = 0.1, -0.1, 0.3, left, 0.2, 1.0
    return obs


def actions(mask) -> set[int]:
    return {int(a) for a in np.flatnonzero(mask)}


def test_the_mask_narrows_to_the_moves_toward_the_destination_only_when_every_buffer_is_empty():
    valid = np.ones(5, np.uint8)
    assert actions(homing_mask(observation(0.3, -0.1), valid)) == {EAST, SOUTH}
    assert actions(homing_mask(observation(-0.3, 0.0), valid)) == {WEST}
    assert actions(homing_mask(observation(0.0, 0.2), valid)) == {NORTH}
    assert actions(homing_mask(observation(0.3, -0.1, (0.0, 1e-6)), valid)) == set(range(5))   # data left: as given
    assert actions(homing_mask(observation(0.0, 0.0), valid)) == set(range(5))                 # at p_F: as given
    no_east = np.array([1, 1, 1, 1, 0], np.uint8)
    assert actions(homing_mask(observation(0.3, -0.1), no_east)) == {SOUTH}                     # never widens
    assert actions(homing_mask(observation(0.3, 0.0), no_east)) == actions(no_east)            # none left: as given
    batch = np.stack([observation(0.3, -0.1), observation(0.3, -0.1, (0.5, 0.0))])
    narrowed = homing_mask(batch, np.ones((2, 5), np.uint8))
    assert narrowed.dtype == np.uint8 and actions(narrowed[0]) == {EAST, SOUTH} and actions(narrowed[1]) == set(range(5))
    assert buffers_empty(batch).tolist() == [True, False]
    assert buffers_empty(np.zeros((3, 4 + 6 * 16), np.float32)).all()           # padded slots of a family's batch


def test_once_the_buffers_are_empty_the_narrowed_mask_holds_only_valid_moves_that_shorten_the_route(world):
    """Naive empties the buffers, then random valid actions take the UAV anywhere its margin allows: at every such
    step the narrowed mask is a non-empty subset of the mask, and each of its moves shortens the L1 route to p_F."""
    s = world.scenario
    env, rng, checked = HarvestEnv(world=world), np.random.default_rng(0), 0
    fi, fj = s.destination_index
    for seed in range(1_000_000, 1_000_012):
        rule = NaivePolicy.for_scenario(s, s.num_devices)
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            mask = info["action_mask"]
            if not env.remaining_data().any():
                assert buffers_empty(obs)
                narrowed = homing_mask(obs, mask)
                i, j = s.lattice_index(env.uav_xy)
                assert narrowed.any() and not (narrowed & ~mask.astype(bool)).any()
                for a in actions(narrowed):
                    assert a != HOVER
                    assert abs(i + DX[a] - fi) + abs(j + DY[a] - fj) == abs(i - fi) + abs(j - fj) - 1
                checked += 1
                action = int(rng.choice(np.flatnonzero(mask)))
            else:
                assert not buffers_empty(obs)
                action = rule.act(obs, mask)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
    assert checked > 100


@pytest.fixture(scope="module")
def emptied_seed(world):
    """A placement on which the shipped policy empties every buffer at w = (1, 0), then detours on its way home."""
    policy, env = MosacPolicy.load(SHIPPED), HarvestEnv(world=world)
    for seed in range(1_000_000, 1_000_040):
        home = way_home(env, lambda o, m: policy.act(o, m, DATA_FIRST), seed)
        if home is not None and home["spent"] > home["shortest"] + 5:
            return seed
    raise AssertionError("no placement of 1 000 000–1 000 039 where the shipped policy detours home")


def test_a_policy_that_homes_spends_the_shortest_route_home_and_collects_what_it_collected_without(world,
                                                                                                  emptied_seed):
    env = HarvestEnv(world=world)
    for homing in (False, True):
        policy = MosacPolicy.load(SHIPPED, homing=homing)
        home = way_home(env, lambda o, m: policy.act(o, m, DATA_FIRST), emptied_seed)
        assert home["arrived"]
        if homing:
            assert home["spent"] == pytest.approx(home["shortest"])
        else:
            assert home["spent"] > home["shortest"] + 5
    free, held = MosacPolicy.load(SHIPPED), MosacPolicy.load(SHIPPED, homing=True)
    saved = []
    for seed in range(1_000_000, 1_000_008):                       # the same data on every mission, no more battery
        roamed, homed = (fly(env, lambda o, m, p=p: p.act(o, m, DATA_FIRST), seed=seed) for p in (free, held))
        assert homed.data == roamed.data and homed.battery_used <= roamed.battery_used
        saved.append(roamed.battery_used - homed.battery_used)
    assert max(saved) > 0


def test_sampled_decisions_home_too_and_switching_mode_keeps_the_rule(world):
    held = MosacPolicy.load(SHIPPED, homing=True)
    sampled = held.with_mode(False)
    assert sampled.homing and not sampled.greedy and held.with_mode(True).homing
    env, rng = HarvestEnv(world=world), np.random.default_rng(1)
    obs, info = env.reset(seed=1_000_000)
    rows, masks = [], []
    for _ in range(40):                                   # observations of one mission, every buffer then emptied
        rows.append(obs.copy())
        masks.append(info["action_mask"].copy())
        obs, _, terminated, truncated, info = env.step(int(rng.choice(np.flatnonzero(info["action_mask"]))))
        if terminated or truncated:
            break
    obs = np.repeat(np.stack(rows), 50, axis=0)
    obs[:, 4 + 3::6] = 0.0
    mask = np.repeat(np.stack(masks), 50, axis=0)
    w = np.tile(np.float32([0.5, 0.5]), (len(obs), 1))
    toward = homing_mask(obs, mask).astype(bool)
    assert (toward.sum(-1) < mask.sum(-1)).any()
    assert toward[np.arange(len(obs)), sampled.act_batch(obs, mask, w)].all()
    free = MosacPolicy.load(SHIPPED, greedy=False).act_batch(obs, mask, w)
    assert not toward[np.arange(len(obs)), free].all()          # without the rule, sampling strays


def test_the_policy_node_with_homing_flies_the_in_process_policys_mission(emptied_seed):
    pol = PolicyServer(load_node_params("policy_node", None, {"preference": list(DATA_FIRST), "homing": True}))
    g = LocalGraph([Simulator(load_node_params("sim_node", None, {"seed": emptied_seed})),
                    Devices(load_node_params("device_node")), Scheduler(load_node_params("scheduler_node")), pol])
    transitions = []
    g.tap(tp.TRANSITION, lambda m: transitions.append(parse_transition(m)))
    g.start()
    g.run()
    assert pol.label.endswith("torch, homing)")
    policy = MosacPolicy.load(SHIPPED, homing=True)
    assert_same_mission(transitions, replay(emptied_seed, lambda n, obs, mask: policy.act(obs, mask, DATA_FIRST)))
