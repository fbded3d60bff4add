"""Reading YAML files in ROS 2 parameter format, without ROS.

A ROS 2 parameter file maps node names to ``{"ros__parameters": {...}}``; the key ``/**`` applies to every
node. The simulator, the nodes and the trainer read the same files, so this is the one place that knows the
format. Files are parsed with ``yaml.safe_load``.
"""

from pathlib import Path
from typing import Any

import yaml

WILDCARD = "/**"


class ParameterFileError(ValueError):
    """A parameter file that cannot be read or has the wrong shape."""


def read_parameter_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """Return ``{node_name: parameters}`` from a ROS 2 parameter file."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterFileError(f"parameter file not found: {path}") from None
    except yaml.YAMLError as err:
        raise ParameterFileError(f"{path}: not valid YAML: {err}") from None
    if not isinstance(document, dict):
        raise ParameterFileError(f"{path}: expected a mapping of node names, got {type(document).__name__}")
    nodes: dict[str, dict[str, Any]] = {}
    for node, body in document.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ParameterFileError(f"{path}: node {node!r} has no 'ros__parameters' mapping")
        parameters = body["ros__parameters"]
        if not isinstance(parameters, dict):
            raise ParameterFileError(f"{path}: {node}.ros__parameters must be a mapping")
        nodes[str(node).lstrip("/") if node != WILDCARD else WILDCARD] = parameters
    return nodes


def node_parameters(path: str | Path, node: str) -> dict[str, Any]:
    """Parameters a node named ``node`` receives from ``path``: the wildcard section, then its own."""
    nodes = read_parameter_file(path)
    merged = dict(nodes.get(WILDCARD, {}))
    merged.update(nodes.get(node.lstrip("/"), {}))
    return merged
