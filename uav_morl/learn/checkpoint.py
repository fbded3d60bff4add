"""Policy checkpoints: tensors and plain metadata only, loaded with ``torch.load(weights_only=True)``.

A checkpoint carries what a policy needs to be used safely elsewhere: the observation layout, K, the action
and objective counts, the network widths and the scenario's fingerprint and parameters. Loading one against a
different scenario fails with a message listing what differs. Only saving and loading need torch: the metadata
and its check serve a policy exported to ONNX (:mod:`uav_morl.learn.onnx_policy`) too, in a process without torch.
"""

from pathlib import Path
from typing import Any

from msg_adapters.quoting import quote
from uav_morl import UserError
from uav_morl.scenario import Scenario
from uav_morl.sim.family import Family
from uav_morl.sim.observation import observation_names
from uav_morl.sim.uav import NUM_ACTIONS

FORMAT = "uav_morl.mosac/1"


class CheckpointMismatch(UserError, ValueError):
    """A checkpoint made for another scenario or observation layout."""


class CheckpointError(UserError, ValueError):
    """A file that is not a readable, complete uav_morl policy checkpoint (metadata missing a key, tensors that do
    not fit the network the metadata describes)."""


METADATA = {"format": str, "num_devices": int, "observation_layout": list, "num_actions": int,
            "num_objectives": int, "hidden": list, "scenario_fingerprint": str, "scenario": dict}
"""The metadata keys every policy checkpoint carries, and their types."""


def check_metadata(meta: dict[str, Any], path: str | Path = "checkpoint") -> None:
    """Raise :class:`CheckpointError` naming the first key that is missing or of the wrong kind."""
    for key, kind in METADATA.items():
        if key not in meta:
            raise CheckpointError(f"{path}: its metadata lacks {key!r} (a policy checkpoint has "
                                  f"{', '.join(METADATA)})")
        if not isinstance(meta[key], kind) or isinstance(meta[key], bool):
            raise CheckpointError(f"{path}: metadata {key!r} must be a {kind.__name__}, got {quote(meta[key])}")
    if not all(isinstance(h, int) and 0 < h <= 65536 for h in meta["hidden"]) or not meta["hidden"]:
        raise CheckpointError(f"{path}: metadata 'hidden' must list layer widths, got {quote(meta['hidden'])}")
    if (meta["num_actions"], meta["num_objectives"]) != (NUM_ACTIONS, 2):
        raise CheckpointError(f"{path}: a policy of {meta['num_actions']} actions and {meta['num_objectives']} "
                              f"objectives; this system has {NUM_ACTIONS} and 2")


def load_state(module, state: dict, path: str | Path = "checkpoint") -> None:
    """``module.load_state_dict(state)``, a mismatch of names or shapes reported as :class:`CheckpointError`."""
    try:
        module.load_state_dict(state)
    except (RuntimeError, KeyError, TypeError, ValueError) as err:
        first = next((line.strip() for line in str(err).splitlines() if "size mismatch" in line or "Missing" in line
                      or "Unexpected" in line), str(err))
        raise CheckpointError(f"{path}: its tensors do not fit the network its metadata describes "
                              f"({quote(first, 160)})") from None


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
        raise CheckpointError(f"{path}: not a readable uav_morl checkpoint ({type(err).__name__}: "
                              f"{quote(str(err), 120)})") from None


def check_compatible(meta: dict[str, Any], scenario: Scenario, path: str | Path = "checkpoint") -> None:
    """Raise :class:`CheckpointMismatch` naming every difference between the checkpoint and ``scenario``."""
    if meta.get("format") != FORMAT:
        raise CheckpointMismatch(f"{path}: format {quote(meta.get('format'))}, expected {FORMAT!r}")
    check_metadata(meta, path)
    if "family" in meta:                 # a generalist: any scenario of its family
        why = Family.described(meta["family"], Scenario.from_mapping(meta["scenario"])).outside(scenario)
        if why is not None:
            raise CheckpointMismatch(f"{path} was trained for a family of scenarios without this one: {why}")
        return
    problems = []
    if meta["num_devices"] != scenario.num_devices:
        problems.append(f"K = {meta['num_devices']} in the checkpoint, {scenario.num_devices} in the scenario")
    if meta["observation_layout"] != observation_names(scenario.num_devices):
        problems.append("the observation layout differs")
    # either fingerprint: the city's content (today's), or the path-spelling one that older checkpoints carry
    # (the shipped policy among them), recomputed with the checkpoint's own spelling of city_file
    if meta["scenario_fingerprint"] not in scenario.fingerprints(meta["scenario"].get("city_file")):
        current = scenario.parameters()
        for key, value in meta["scenario"].items():
            if key != "city_file" and current.get(key) != value:
                problems.append(f"{key} = {quote(value)} in the checkpoint, {quote(current.get(key))} in the "
                                f"scenario")
        if not problems:
            problems.append("the city differs (same parameters, different city file contents)")
    if problems:
        raise CheckpointMismatch(f"{path} was trained for another scenario: " + "; ".join(problems))
