"""Policy checkpoints: tensors and plain metadata only, loaded with ``torch.load(weights_only=True)``.

A checkpoint carries what a policy needs to be used safely elsewhere: the observation layout, K, the action
and objective counts, the network widths and the scenario's fingerprint and parameters. Loading one against a
different scenario fails with a message listing what differs. Only saving and loading need torch: the metadata
and its check serve a policy exported to ONNX (:mod:`uav_morl.learn.onnx_policy`) too, in a process without torch.
"""

from pathlib import Path
from typing import Any

from uav_morl.scenario import Scenario
from uav_morl.sim.observation import observation_names
from uav_morl.sim.uav import NUM_ACTIONS

FORMAT = "uav_morl.mosac/1"


class CheckpointMismatch(ValueError):
    """A checkpoint made for another scenario or observation layout."""


def policy_metadata(scenario: Scenario, hidden: list[int], algorithm: str, step: int) -> dict[str, Any]:
    return {"format": FORMAT, "algorithm": algorithm, "step": int(step), "hidden": list(hidden),
            "num_devices": scenario.num_devices, "observation_layout": observation_names(scenario.num_devices),
            "num_actions": NUM_ACTIONS, "num_objectives": 2, "scenario_fingerprint": scenario.fingerprint(),
            "scenario": scenario.parameters()}


def save(path: str | Path, payload: dict[str, Any]) -> Path:
    """Write atomically (a killed run never leaves half a checkpoint)."""
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)
    return path


def load(path: str | Path) -> dict[str, Any]:
    import torch

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"checkpoint not found: {path}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for corrupt or unsafe files
        raise ValueError(f"{path}: not a readable uav_morl checkpoint ({type(err).__name__}: {err})") from None


def check_compatible(meta: dict[str, Any], scenario: Scenario, path: str | Path = "checkpoint") -> None:
    """Raise :class:`CheckpointMismatch` naming every difference between the checkpoint and ``scenario``."""
    if meta.get("format") != FORMAT:
        raise CheckpointMismatch(f"{path}: format {meta.get('format')!r}, expected {FORMAT!r}")
    problems = []
    if meta["num_devices"] != scenario.num_devices:
        problems.append(f"K = {meta['num_devices']} in the checkpoint, {scenario.num_devices} in the scenario")
    if meta["observation_layout"] != observation_names(scenario.num_devices):
        problems.append("the observation layout differs")
    if meta["scenario_fingerprint"] != scenario.fingerprint():
        current = scenario.parameters()
        for key, value in meta["scenario"].items():
            if current.get(key) != value:
                problems.append(f"{key} = {value!r} in the checkpoint, {current.get(key)!r} in the scenario")
        if not problems:
            problems.append("the city differs (same parameters, different city file contents)")
    if problems:
        raise CheckpointMismatch(f"{path} was trained for another scenario: " + "; ".join(problems))
