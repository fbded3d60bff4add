"""A policy checkpoint as an ONNX model, for a policy server without torch (``uav-morl export --onnx``).

The graph is :class:`~uav_morl.learn.policy.MosacPolicy` from the raw observation on: the device ordering
(``device_order: nearest``) of :func:`~uav_morl.learn.networks.network_input`, the MLP, the mask and the softmax, traced from the same modules, so nothing is written twice.
Inputs ``observation`` (B, 4 + 6K) float32, ``preference`` (B, M) float32, ``mask`` (B, |A|) uint8; outputs
``probabilities`` (B, |A|) float32, exactly 0 where masked, and ``action`` (B,) int64, the greedy one. The
checkpoint's metadata goes into ``metadata_props`` (:mod:`uav_morl.learn.onnx_policy` reads it back).

The exporter is torch's TorchScript-based one (``dynamo=False``, deprecated since torch 2.9 but there in 2.13): the
dynamo-based one needs onnxscript besides onnx. Its ``argsort`` takes the ``stable`` flag for an ``out=`` argument
and refuses it, so during the export ``aten::argsort`` is given as ONNX ``TopK`` over the whole axis, which breaks
ties by the lower index: the stable order (two devices at the same distance keep their numbering, as in torch).

An export is written only once it decides as the torch policy does on observations of real missions — flown by
the policy itself in the batched simulator, over many placements and preferences: the same greedy action on
every one and π within :data:`PROBABILITY_TOLERANCE`. The figures go into the model's metadata.
"""

import hashlib
import io
import json
import time
import warnings
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from uav_morl.learn.mosac import MASKED_LOGIT, masked_policy
from uav_morl.learn.networks import Actor
from uav_morl.learn.onnx_policy import EXPORT_FORMAT, INPUTS, OUTPUTS, OnnxPolicy, model_metadata, open_session
from uav_morl.learn.policy import MosacPolicy
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.world import World

OPSET = 17
PROBABILITY_TOLERANCE = 1e-5
SAMPLES = 10_000
SAMPLE_SEED = 3_000_000
"""First placement seed of the missions an export is checked on."""


class ExportMismatch(ValueError):
    """An ONNX export that does not decide as the torch policy it was made from."""


class PolicyGraph(nn.Module):
    """What the model computes: π(·|s, w) over the valid actions and the greedy action, as MosacPolicy does."""

    def __init__(self, actor: Actor):
        super().__init__()
        self.actor = actor

    def forward(self, observation: torch.Tensor, preference: torch.Tensor, mask: torch.Tensor):
        valid = mask != 0
        logits = self.actor(observation, preference)
        pi, _ = masked_policy(logits, valid)
        return pi, logits.masked_fill(~valid, MASKED_LOGIT).argmax(dim=-1)


def _argsort_as_topk(g, values, *args):
    """``aten::argsort`` (with or without ``stable``) as ``TopK`` over the whole axis, ties to the lower index."""
    from torch.onnx import symbolic_helper

    dim, descending = args[-2:]
    axis = symbolic_helper._get_const(dim, "i", "dim")
    largest = symbolic_helper._get_const(descending, "b", "descending")
    length = g.op("Gather", g.op("Shape", values), g.op("Constant", value_t=torch.tensor([axis])), axis_i=0)
    _, indices = g.op("TopK", values, length, axis_i=axis, largest_i=int(largest), sorted_i=1, outputs=2)
    return indices


@contextmanager
def _stable_argsort():
    torch.onnx.register_custom_op_symbolic("aten::argsort", _argsort_as_topk, OPSET)
    try:
        yield
    finally:
        torch.onnx.unregister_custom_op_symbolic("aten::argsort", OPSET)


def to_onnx(policy: MosacPolicy):
    """The policy's graph as an ``onnx.ModelProto``, batch size free."""
    try:
        import onnx
    except ImportError:
        raise ModuleNotFoundError("uav-morl export needs the onnx package: pip install -e .[onnx]") from None

    meta = policy.meta
    batch = 2
    example = (torch.zeros(batch, len(meta["observation_layout"])),
               torch.full((batch, meta["num_objectives"]), 1.0 / meta["num_objectives"]),
               torch.ones(batch, meta["num_actions"], dtype=torch.uint8))
    buffer = io.BytesIO()
    with _stable_argsort(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)      # the TorchScript exporter, chosen above
        torch.onnx.export(PolicyGraph(policy.actor).eval(), example, buffer, dynamo=False, opset_version=OPSET,
                          input_names=list(INPUTS), output_names=list(OUTPUTS),
                          dynamic_axes={name: {0: "batch"} for name in INPUTS + OUTPUTS})
    model = onnx.load_from_string(buffer.getvalue())
    model.producer_name, model.producer_version = "uav_morl", torch.__version__
    model.doc_string = (f"{meta.get('algorithm', 'MOSAC')} policy at step {meta.get('step')}: π(·|s, w) and the "
                        f"greedy action from the raw observation, the preference and the action mask")
    return model


def set_metadata(model, meta: dict, export: dict) -> None:
    """The checkpoint's metadata, and how it was exported, as ``metadata_props`` (one JSON value per key)."""
    import onnx

    del model.metadata_props[:]
    onnx.helper.set_model_props(model, {key: json.dumps(value) for key, value in {**meta, "export": export}.items()})


@dataclass(frozen=True)
class MissionSample:
    observation: np.ndarray
    mask: np.ndarray
    preference: np.ndarray
    missions: int
    """Missions the observations come from (finished or running when the sample was full)."""


def mission_observations(policy: MosacPolicy, world: World, count: int, seed: int = SAMPLE_SEED,
                         num_envs: int = 64) -> MissionSample:
    """``count`` observations, masks and preferences of missions flown by ``policy`` in ``world``.

    Env e starts from placement seed ``seed + e`` and draws its next placements itself (auto-reset); each mission
    has a preference drawn uniformly on the simplex. Half the envs act greedily (the states a server meets), the
    other half sample π (the states around them).
    """
    rng = np.random.default_rng(seed)
    greedy = policy.with_mode(True)
    sampled = MosacPolicy(policy.actor, policy.meta, greedy=False, seed=seed, homing=policy.homing)
    sampling = np.arange(num_envs) % 2 == 1
    batch = HarvestBatch(num_envs, world=world)
    obs, info = batch.reset(seed=seed)
    mask = info["action_mask"]
    preference = rng.dirichlet(np.ones(policy.meta["num_objectives"]), num_envs).astype(np.float32)
    seen: dict[str, list[np.ndarray]] = {"observation": [], "mask": [], "preference": []}
    missions, taken = num_envs, 0
    while taken < count:
        for key, value in (("observation", obs), ("mask", mask), ("preference", preference)):
            seen[key].append(value.copy())
        taken += num_envs
        actions = np.where(sampling, sampled.act_batch(obs, mask, preference), greedy.act_batch(obs, mask, preference))
        obs, _, _, _, info = batch.step(actions)
        mask = info["action_mask"]
        if "episode_done" in info:
            done = info["episode_done"]
            preference[done] = rng.dirichlet(np.ones(preference.shape[1]), len(done))
            missions += len(done)
    out = {key: np.concatenate(value)[:count] for key, value in seen.items()}
    return MissionSample(out["observation"], out["mask"], out["preference"], missions)


@dataclass(frozen=True)
class Agreement:
    """How an export decides beside the torch policy on a sample of mission observations."""

    samples: int
    missions: int
    greedy_same: int
    max_probability_difference: float
    max_masked_probability: float

    @property
    def ok(self) -> bool:
        return (self.greedy_same == self.samples and self.max_probability_difference <= PROBABILITY_TOLERANCE
                and self.max_masked_probability == 0.0)

    def summary(self) -> str:
        return (f"greedy action the same on {self.greedy_same:,}/{self.samples:,} observations of {self.missions:,} "
                f"missions, max |Δp| = {self.max_probability_difference:.1e}, largest masked p = "
                f"{self.max_masked_probability:g}")


def agreement(policy: MosacPolicy, exported: OnnxPolicy, sample: MissionSample) -> Agreement:
    obs, mask, preference = sample.observation, sample.mask, sample.preference
    with torch.no_grad():
        logits = policy.actor(torch.as_tensor(obs), torch.as_tensor(preference))
        reference, _ = masked_policy(logits, torch.as_tensor(mask).bool())
    pi = exported.probabilities(obs, mask, preference)
    greedy = OnnxPolicy(exported.session, exported.meta, greedy=True, homing=policy.homing).act_batch(obs, mask,
                                                                                                     preference)
    same = int((greedy == policy.with_mode(True).act_batch(obs, mask, preference)).sum())
    return Agreement(len(obs), sample.missions, same, float(np.abs(pi - reference.numpy()).max()),
                     float(pi[mask == 0].max(initial=0.0)))


@dataclass(frozen=True)
class Export:
    path: Path
    agreement: Agreement
    seconds: float


def export_onnx(source: str | Path, out: str | Path, world: World, samples: int = SAMPLES,
                seed: int = SAMPLE_SEED) -> Export:
    """Export the checkpoint ``source`` (made for ``world``'s scenario) to ``out``, checked on ``samples``
    mission observations first; raises :class:`ExportMismatch` (and writes nothing) if it decides otherwise."""
    started = time.perf_counter()
    source, out = Path(source), Path(out)
    policy = MosacPolicy.load(source, world.scenario)
    model = to_onnx(policy)
    export = {"format": EXPORT_FORMAT, "source": source.name,
              "source_sha256": hashlib.sha256(source.read_bytes()).hexdigest(), "opset": OPSET,
              "torch": torch.__version__}
    set_metadata(model, policy.meta, export)
    session = open_session(model.SerializeToString(), out)
    exported = OnnxPolicy(session, model_metadata(session, out))
    checked = agreement(policy, exported, mission_observations(policy, world, samples, seed))
    if not checked.ok:
        raise ExportMismatch(f"{out}: the export does not decide as {source} does ({checked.summary()}; tolerance "
                             f"{PROBABILITY_TOLERANCE:g}); not written")
    set_metadata(model, policy.meta, {**export, "checked": {**asdict(checked), "seed": seed}})
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_bytes(model.SerializeToString())
    tmp.replace(out)
    return Export(out, checked, time.perf_counter() - started)
