"""Helpers of the node-graph tests: unique DDS domains, a listener on the graph, the in-process replay."""

import itertools
import json
import os
import time

import numpy as np

from uav_morl.learn.policy import MosacPolicy
from uav_morl.nodes.params import load_node_params
from uav_morl.sim.env import HarvestEnv

SHIPPED = os.path.join(os.path.dirname(__file__), "..", "params", "policies", "mosac_tau", "policy.pt")
_domains = itertools.count()


def unique_domain() -> int:
    """A DDS domain no other test uses: 1..232 split between pytest-xdist's workers (``PYTEST_XDIST_WORKER``
    ``gwN`` of ``PYTEST_XDIST_WORKER_COUNT``), then a counter in the worker's share, from an offset by the pid (a
    second suite run beside this one starts elsewhere in it)."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw"))
    share = 232 // workers
    return 1 + worker * share + (os.getpid() + next(_domains)) % share


def replay(seed: int, decide, steps: int | None = None):
    """Fly ``HarvestEnv`` with ``decide(step, obs, mask) -> action``; per step (position, mask, reward, action)."""
    env = HarvestEnv()
    obs, info = env.reset(seed=seed)
    out = []
    n = 0
    done = False
    while not done and (steps is None or n < steps):
        mask = info["action_mask"]
        x, y = env.uav_xy
        a = int(decide(n, obs, mask))
        obs, r, term, trunc, info = env.step(a)
        out.append({"position": [x, y], "mask": [int(v) for v in mask], "reward": r, "action": a,
                    "terminated": term})
        done = term or trunc
        n += 1
    return out


def assert_same_mission(transitions: list[dict], replayed: list[dict]) -> None:
    """The graph's /mission/transition records equal the in-process env's steps, field by field."""
    assert len(transitions) == len(replayed), (len(transitions), len(replayed))
    for tr, ref in zip(transitions, replayed):
        step = tr["step"]
        assert tr["position"] == ref["position"], f"step {step}"
        assert tr["mask"] == ref["mask"], f"step {step}"
        assert tr["action"] == ref["action"], f"step {step}"
        assert np.array_equal(np.asarray(tr["reward"], np.float32), ref["reward"]), f"step {step}"
        assert tr["terminated"] == ref["terminated"], f"step {step}"


def mosac(preference_of_step):
    """A decide() for :func:`replay`: the shipped policy, greedy, with the preference of each step, homing as the
    policy node's parameters say (``params/mission.yaml``: on)."""
    policy = MosacPolicy.load(SHIPPED, homing=load_node_params("policy_node").homing)
    return lambda n, obs, mask: policy.act(obs, mask, np.asarray(preference_of_step(n), np.float32))


def transitions_of(messages) -> list[dict]:
    return [json.loads(m.data) for m in messages]


def wait_until(condition, timeout: float, poll=None, interval: float = 0.01) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if poll is not None:
            poll()
        if condition():
            return True
        time.sleep(interval)
    return False
