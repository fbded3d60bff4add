"""The ONNX export of a policy and its server without torch: it decides as the torch policy does on mission
observations (device ordering included), carries the checkpoint's metadata, is served by the
policy node through onnxruntime with torch never imported, and a missing, corrupt or foreign file is refused in
one line naming it."""

import contextlib
import dataclasses
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from graph_support import SHIPPED, assert_same_mission, mosac, replay, unique_domain
from msg_adapters import topics as tp
from msg_adapters.transition import parse_transition
from uav_morl.cli import main
from uav_morl.learn import checkpoint
from uav_morl.learn.mosac import masked_policy
from uav_morl.learn.onnx_export import PROBABILITY_TOLERANCE, export_onnx, mission_observations
from uav_morl.learn.onnx_policy import OnnxPolicy
from uav_morl.learn.policy import MosacPolicy
from uav_morl.nodes.device_node import Devices
from uav_morl.nodes.params import load_node_params
from uav_morl.nodes.policy_node import PolicyServer
from uav_morl.nodes.scheduler_node import Scheduler
from uav_morl.nodes.sim_node import Simulator
from uav_morl.runtime.local import LocalGraph
from uav_morl.sim.homing import buffers_empty, homing_mask

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The shipped policy exported by ``uav-morl export`` (which checks it on 10 000 observations itself)."""
    out = tmp_path_factory.mktemp("onnx") / "policy.onnx"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        rc = main(["export", "--onnx", str(SHIPPED), "--out", str(out)])
    assert rc == 0
    return out, printed.getvalue()


@pytest.fixture(scope="module")
def shipped():
    return MosacPolicy.load(SHIPPED)


def torch_decisions(policy: MosacPolicy, obs, mask, preference):
    with torch.no_grad():
        logits = policy.actor(torch.as_tensor(obs), torch.as_tensor(preference))
        pi, _ = masked_policy(logits, torch.as_tensor(mask).bool())
    return pi.numpy(), policy.with_mode(True).act_batch(obs, mask, preference)


def test_the_export_command_reports_its_check_on_ten_thousand_mission_observations(exported):
    _, printed = exported
    assert "greedy action the same on 10,000/10,000 observations" in printed
    assert "max |Δp| = " in printed and "largest masked p = 0" in printed


def test_the_export_decides_as_the_torch_policy_on_observations_of_other_missions(exported, shipped, world):
    sample = mission_observations(shipped, world, 10_000, seed=4_000_000)     # not the export's own sample
    assert sample.missions > 100
    onnx = OnnxPolicy.load(exported[0], world.scenario)
    pi = onnx.probabilities(sample.observation, sample.mask, sample.preference)
    greedy = onnx.act_batch(sample.observation, sample.mask, sample.preference)
    reference, reference_greedy = torch_decisions(shipped, sample.observation, sample.mask, sample.preference)
    assert np.array_equal(greedy, reference_greedy)                          # 10 000 of 10 000
    assert np.abs(pi - reference).max() <= PROBABILITY_TOLERANCE
    assert np.all(pi[sample.mask == 0] == 0.0)
    np.testing.assert_allclose(pi.sum(axis=1), 1.0, atol=1e-6)
    assert [onnx.act(o, m, w) for o, m, w in zip(sample.observation[:50], sample.mask[:50],
                                                  sample.preference[:50])] == list(reference_greedy[:50])


def test_devices_at_the_same_distance_keep_their_numbering_as_in_torch(exported, shipped, world):
    """Ties in the nearest-first key (same distance, or two empty devices) are ordered by device number in both."""
    sample = mission_observations(shipped, world, 2_000, seed=5_000_000)
    obs = sample.observation.copy()
    devices = obs[:, 4:].reshape(len(obs), 6, 6)
    devices[:, :, 2] = np.round(devices[:, :, 2] * 4) / 4                    # many equal distances
    devices[::3, ::2, 3] = 0.0                                                 # and empty devices among them
    devices[1::7, :, 2] = devices[1::7, :1, 2]                                 # all six at one distance
    obs[:, 4:] = devices.reshape(len(obs), 36)
    onnx = OnnxPolicy.load(exported[0])
    reference, reference_greedy = torch_decisions(shipped, obs, sample.mask, sample.preference)
    assert np.abs(onnx.probabilities(obs, sample.mask, sample.preference) - reference).max() <= PROBABILITY_TOLERANCE
    assert np.array_equal(onnx.act_batch(obs, sample.mask, sample.preference), reference_greedy)


def test_the_model_carries_the_checkpoint_metadata_and_its_check(exported, shipped):
    import onnx

    props = {p.key: json.loads(p.value) for p in onnx.load(exported[0]).metadata_props}
    for key, value in shipped.meta.items():
        assert props[key] == value, key
    assert props["scenario_fingerprint"] == shipped.meta["scenario_fingerprint"] and props["num_devices"] == 6
    assert (props["algorithm"], props["step"]) == ("MOSAC-tau", 1_000_000)
    assert props["export"]["source"] == "policy.pt" and len(props["export"]["source_sha256"]) == 64
    checked = props["export"]["checked"]
    assert checked["samples"] == checked["greedy_same"] == 10_000
    assert checked["max_probability_difference"] <= PROBABILITY_TOLERANCE


def test_sampled_actions_follow_pi_and_never_take_a_masked_one(exported, shipped, world):
    sample = mission_observations(shipped, world, 64, seed=7_000_000)
    obs, w = (np.repeat(a[:1], 20_000, axis=0) for a in (sample.observation, sample.preference))
    mask = np.repeat(np.array([[1, 0, 1, 1, 0]], np.uint8), 20_000, axis=0)
    policy = OnnxPolicy.load(exported[0], greedy=False, seed=1)
    actions = policy.act_batch(obs, mask, w)
    assert mask[0, actions].all()
    frequencies = np.bincount(actions, minlength=5) / len(actions)
    np.testing.assert_allclose(frequencies, policy.probabilities(obs[:1], mask[:1], w[:1])[0], atol=0.015)


def test_with_homing_the_export_decides_as_the_torch_policy_and_only_toward_the_destination(exported, shipped, world):
    sample = mission_observations(shipped, world, 2_000, seed=6_000_000)
    obs = sample.observation.copy()
    obs[:, 4 + 3::6] = 0.0                                          # every buffer empty
    torch_home = MosacPolicy(shipped.actor, shipped.meta, homing=True).act_batch(obs, sample.mask, sample.preference)
    onnx_home = OnnxPolicy.load(exported[0], homing=True).act_batch(obs, sample.mask, sample.preference)
    np.testing.assert_array_equal(onnx_home, torch_home)
    toward = homing_mask(obs, sample.mask)
    assert toward[np.arange(len(obs)), onnx_home].all() and (toward.sum(-1) < sample.mask.sum(-1)).mean() > 0.5
    left = ~buffers_empty(sample.observation)                        # data left: the policy's own decisions
    assert left.mean() > 0.5
    held, free = (p.act_batch(sample.observation[left], sample.mask[left], sample.preference[left])
                  for p in (OnnxPolicy.load(exported[0], homing=True), shipped.with_mode(True)))
    np.testing.assert_array_equal(held, free)


def onnx_graph(policy_path, seed, preference):
    pol = PolicyServer(load_node_params("policy_node", None, {"policy": str(policy_path),
                                                              "preference": list(preference)}))
    g = LocalGraph([Simulator(load_node_params("sim_node", None, {"seed": seed})),
                    Devices(load_node_params("device_node")), Scheduler(load_node_params("scheduler_node")), pol])
    transitions = []
    g.tap(tp.TRANSITION, lambda m: transitions.append(parse_transition(m)))
    return g, pol, transitions


@pytest.mark.parametrize("seed", [1_000_000, 1_000_005])
def test_the_graph_with_the_onnx_policy_flies_the_torch_policys_mission(exported, seed):
    g, pol, transitions = onnx_graph(exported[0], seed, (0.3, 0.7))
    g.start()
    g.run()
    assert pol.label == "MOSAC-tau (policy.onnx, onnxruntime, homing)"
    assert pol.counters["decisions"] == len(transitions) > 10
    assert_same_mission(transitions, replay(seed, mosac(lambda n: (0.3, 0.7))))


NO_TORCH = """
import importlib.abc, sys

class NoTorch(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "torch" or name.startswith("torch."):
            raise ImportError(f"{name} imported by the ONNX policy node")

sys.meta_path.insert(0, NoTorch())
"""

SERVE_WITHOUT_TORCH = NO_TORCH + """
import json
from msg_adapters import topics as tp
from msg_adapters.transition import parse_transition
from uav_morl.nodes.factory import build_node
from uav_morl.nodes.params import load_node_params
from uav_morl.runtime.local import LocalGraph

overrides = {"sim_node": {"seed": int(sys.argv[2])}, "policy_node": {"policy": sys.argv[1], "preference": [0.8, 0.2]}}
nodes = [build_node(name, load_node_params(name, None, overrides.get(name)))
         for name in ("sim_node", "device_node", "scheduler_node", "policy_node")]
g = LocalGraph(nodes)
transitions = []
g.tap(tp.TRANSITION, lambda m: transitions.append(parse_transition(m)))
g.start()
g.run()
pol = nodes[-1]
print(json.dumps({"torch": "torch" in sys.modules, "label": pol.label, "decisions": pol.counters["decisions"],
                  "actions": [t["action"] for t in transitions]}))
"""


def test_the_policy_node_serves_an_onnx_policy_without_importing_torch(exported):
    seed = 1_000_002
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run([sys.executable, "-c", SERVE_WITHOUT_TORCH, str(exported[0]), str(seed)],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    served = json.loads(run.stdout.strip().splitlines()[-1])
    assert served["torch"] is False and served["label"].endswith("onnxruntime, homing)")
    expected = [step["action"] for step in replay(seed, mosac(lambda n: (0.8, 0.2)))]
    assert served["decisions"] == len(expected) and served["actions"] == expected


ENTRY_WITHOUT_TORCH = NO_TORCH + """
import os, signal
signal.signal(signal.SIGALRM, lambda *a: os._exit(0))      # serving: enough
signal.alarm(int(sys.argv[2]))
sys.argv = ["policy_node", "--runtime", "dds", "-p", f"policy:={sys.argv[1]}"]
from uav_morl.runtime import main
sys.exit(main.policy_node())
"""


def test_the_policy_node_process_started_as_the_launcher_starts_it_serves_onnx_without_torch(exported):
    env = {**os.environ, "ROS_DOMAIN_ID": str(unique_domain()),
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run([sys.executable, "-c", ENTRY_WITHOUT_TORCH, str(exported[0]), "12"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert "serving MOSAC" in run.stderr + run.stdout and "onnxruntime" in run.stderr + run.stdout, run.stderr
    assert "imported by the ONNX policy node" not in run.stderr + run.stdout and run.returncode == 0


# --- refused files ------------------------------------------------------------------------------------------
def policy_node_with(path, **params):
    return PolicyServer(load_node_params("policy_node", None, {"policy": str(path), **params}))


def one_line(err: pytest.ExceptionInfo) -> str:
    text = str(err.value)
    assert "\n" not in text
    return text


def test_a_missing_onnx_file_is_refused_naming_it(tmp_path):
    with pytest.raises(FileNotFoundError) as err:
        policy_node_with(tmp_path / "absent.onnx")
    assert one_line(err) == f"ONNX policy not found: {tmp_path / 'absent.onnx'}"


@pytest.mark.parametrize("damage", ["text", "truncated", "empty"])
def test_a_corrupt_onnx_file_is_refused_naming_it(exported, tmp_path, damage):
    path = tmp_path / "corrupt.onnx"
    whole = exported[0].read_bytes()
    path.write_bytes({"text": b"not a model\n", "truncated": whole[: len(whole) // 2], "empty": b""}[damage])
    with pytest.raises(ValueError) as err:
        policy_node_with(path)
    assert one_line(err).startswith(f"{path}: not a readable ONNX model (")


def test_an_onnx_model_without_the_policy_metadata_is_refused(exported, tmp_path):
    import onnx

    model = onnx.load(exported[0])
    del model.metadata_props[:]
    onnx.save(model, tmp_path / "bare.onnx")
    with pytest.raises(ValueError) as err:
        policy_node_with(tmp_path / "bare.onnx")
    assert one_line(err).startswith(f"{tmp_path / 'bare.onnx'}: an ONNX model but not a uav_morl policy export")


def test_an_onnx_policy_for_another_scenario_is_refused_naming_what_differs(exported, tmp_path):
    text = (ROOT / "params" / "scenario.yaml").read_text()
    assert "initial_data: 3000.0" in text
    (tmp_path / "scenario.yaml").write_text(text.replace("initial_data: 3000.0", "initial_data: 2000.0"))
    (tmp_path / "city.npz").symlink_to(ROOT / "params" / "city.npz")
    with pytest.raises(checkpoint.CheckpointMismatch) as err:
        policy_node_with(exported[0], scenario=str(tmp_path / "scenario.yaml"))
    assert one_line(err) == (f"{exported[0]} was trained for another scenario: "
                             f"initial_data = 3000.0 in the checkpoint, 2000.0 in the scenario")


def test_the_export_command_refuses_a_missing_checkpoint(tmp_path, capsys):
    assert main(["export", "--onnx", str(tmp_path / "absent.pt"), "--out", str(tmp_path / "x.onnx")]) == 2
    assert f"checkpoint not found: {tmp_path / 'absent.pt'}" in capsys.readouterr().err
    assert not (tmp_path / "x.onnx").exists()


def test_an_export_that_decides_otherwise_is_not_written(tmp_path, capsys, monkeypatch):
    import uav_morl.learn.onnx_export as onnx_export

    checked = onnx_export.agreement
    monkeypatch.setattr(onnx_export, "agreement", lambda *args: dataclasses.replace(
        checked(*args), greedy_same=499))                                   # one decision in 500 differs
    out = tmp_path / "policy.onnx"
    assert main(["export", "--onnx", str(SHIPPED), "--out", str(out), "--samples", "500"]) == 1
    assert f"{out}: the export does not decide as {SHIPPED} does (" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
