"""A MOSAC policy exported to ONNX, served with onnxruntime: :class:`MosacPolicy`'s ``act``, without torch.

The model (written by ``uav-morl export``, :mod:`uav_morl.learn.onnx_export`) takes the raw observation (DESIGN
§2's layout), the preference and the action mask (uint8, 1 = valid) and returns π(·|s, w), with masked actions at
exactly 0, and the greedy action. The device ordering is inside it. The checkpoint's
metadata is in the model's ``metadata_props``, one JSON value per key, so a model made for another scenario is
refused as a ``.pt`` is (:func:`uav_morl.learn.checkpoint.check_compatible`).

Nothing here imports torch: a policy server that holds an ``.onnx`` needs onnxruntime and numpy only.
"""

import json
from pathlib import Path

import numpy as np

from uav_morl.learn import checkpoint
from uav_morl.scenario import Scenario
from uav_morl.sim.homing import homing_mask

EXPORT_FORMAT = "uav_morl.mosac.onnx/1"
INPUTS = ("observation", "preference", "mask")
OUTPUTS = ("probabilities", "action")


def session_options():
    """One decision at a time: one thread, run sequentially (more threads only add latency to a 40-input MLP)."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.log_severity_level = 3             # errors only: the server logs what it refuses itself
    return options


def open_session(model: str | Path | bytes, source: str | Path):
    """An onnxruntime session on the CPU for a model's path (or bytes); a file that is no ONNX model fails naming it."""
    import onnxruntime as ort

    if not isinstance(model, bytes):
        model = Path(model)
        if not model.exists():
            raise FileNotFoundError(f"ONNX policy not found: {model}")
        model = str(model)
    try:
        return ort.InferenceSession(model, session_options(), providers=["CPUExecutionProvider"])
    except Exception as err:                   # onnxruntime raises its own types for unreadable or invalid models
        reason = " ".join(str(err).split())
        raise ValueError(f"{source}: not a readable ONNX model ({type(err).__name__}: {reason})") from None


def model_metadata(session, source: str | Path) -> dict:
    """The checkpoint metadata a uav_morl export carries; refuses a model that is not one."""
    props = session.get_modelmeta().custom_metadata_map
    try:
        meta = {key: json.loads(value) for key, value in props.items()}
    except json.JSONDecodeError:
        meta = {}
    export = meta.get("export")
    if not isinstance(export, dict) or export.get("format") != EXPORT_FORMAT or "format" not in meta:
        raise ValueError(f"{source}: an ONNX model but not a uav_morl policy export "
                         f"(no {EXPORT_FORMAT!r} metadata; write one with uav-morl export --onnx)")
    inputs = tuple(i.name for i in session.get_inputs())
    outputs = tuple(o.name for o in session.get_outputs())
    if inputs != INPUTS or outputs != OUTPUTS:
        raise ValueError(f"{source}: the model's inputs {list(inputs)} and outputs {list(outputs)} are not "
                         f"{list(INPUTS)} and {list(OUTPUTS)}")
    return meta


class OnnxPolicy:
    """``act(obs, mask, preference)``, greedy or sampled from π(·|s, w), through onnxruntime.

    Greedy decisions are those of the torch policy (the export is checked to agree); sampled ones draw from the
    same π with a numpy generator, so they are not the torch policy's random stream. With ``homing`` the mask is
    narrowed to the moves toward p_F once every buffer is empty (:mod:`uav_morl.sim.homing`), as in MosacPolicy.
    """

    def __init__(self, session, meta: dict, greedy: bool = True, seed: int = 0, homing: bool = False):
        self.session = session
        self.meta = meta
        self.greedy = greedy
        self.homing = homing
        self.rng = np.random.default_rng(seed)

    @classmethod
    def load(cls, path: str | Path, scenario: Scenario | None = None, greedy: bool = True,
             seed: int = 0, homing: bool = False) -> "OnnxPolicy":
        """Load ``path``; with ``scenario``, refuse a model exported for another one (naming what differs)."""
        session = open_session(path, path)
        meta = model_metadata(session, path)
        if scenario is not None:
            checkpoint.check_compatible(meta, scenario, path)
        return cls(session, meta, greedy, seed, homing)

    def probabilities(self, obs: np.ndarray, mask: np.ndarray, preference: np.ndarray) -> np.ndarray:
        """π(·|s, w) for a batch, (B, |A|) float32; masked actions are 0. The mask is taken as given (homing narrows
        it in :meth:`act_batch` only)."""
        return self._run(OUTPUTS[0], obs, mask, preference)

    def act_batch(self, obs: np.ndarray, mask: np.ndarray, preference: np.ndarray) -> np.ndarray:
        if self.homing:
            mask = homing_mask(obs, mask)
        if self.greedy:
            return self._run(OUTPUTS[1], obs, mask, preference)
        pi = self.probabilities(obs, mask, preference).astype(np.float64)
        cdf = np.cumsum(pi, axis=-1)
        u = self.rng.random((len(pi), 1)) * cdf[:, -1:]
        return (cdf > u).argmax(axis=-1)          # first action whose cumulative mass passes u: never a masked one

    def act(self, obs: np.ndarray, mask: np.ndarray, preference) -> int:
        """One decision for one observation (the policy server's call)."""
        return int(self.act_batch(np.asarray(obs)[None], np.asarray(mask)[None],
                                  np.asarray(preference, dtype=np.float32)[None])[0])

    def _run(self, output: str, obs, mask, preference) -> np.ndarray:
        feed = {"observation": np.asarray(obs, dtype=np.float32), "preference": np.asarray(preference, np.float32),
                "mask": np.asarray(mask, dtype=np.uint8)}
        return self.session.run([output], feed)[0]
