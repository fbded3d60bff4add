"""Reading YAML files in ROS 2 parameter format, without ROS.

A ROS 2 parameter file maps node names to ``{"ros__parameters": {...}}``; the key ``/**`` applies to every
node. The simulator, the nodes and the trainer read the same files, so this is the one place that knows the
format.

Loading is bounded, whatever the file holds: a file over ``MAX_BYTES`` is refused before it is parsed (a 35 MB
file took minutes to reject), YAML aliases are refused (an alias bomb of a kilobyte expands to gigabytes, and the
error message that printed the value ran out of memory), and so is a key given twice in one mapping (YAML would
keep the last silently). The loader is PyYAML's safe loader with those refusals added: no Python objects, no tags
beyond YAML's own. Error messages quote values to a short prefix (:func:`msg_adapters.quoting.quote`).
"""

import re
from pathlib import Path
from typing import Any

import yaml

from msg_adapters.quoting import quote
from uav_morl import UserError

WILDCARD = "/**"
MAX_BYTES = 64 << 10
"""A parameter file is a few kilobytes (the largest shipped, 4 KB); one over 64 KiB is refused unread. YAML is
slow to build: a 1 MiB list of numbers takes seconds even with libyaml."""


class ParameterFileError(UserError, ValueError):
    """A parameter file that cannot be read or has the wrong shape."""


class BoundedLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """``yaml.SafeLoader`` (libyaml's where PyYAML has it) that refuses keys given twice and reads ``1e12`` as a
    number (YAML 1.2 and ROS 2's own parameter parser do; PyYAML's YAML 1.1 wants ``1.0e+12`` and reads ``1e12`` as
    a string). Aliases are refused by :func:`_load` once the document is composed, before anything is built."""

    yaml_implicit_resolvers = {first: list(resolvers) for first, resolvers in
                               yaml.SafeLoader.yaml_implicit_resolvers.items()}

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:                            # an unhashable key: SafeLoader reports it below
                continue
            if duplicate:
                raise yaml.constructor.ConstructorError(None, None, f"key {quote(key)} is given twice in one "
                                                        f"mapping", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


def _load(text: str):
    """The document, composed, checked for aliases (a node reached twice), then built."""
    loader = BoundedLoader(text)
    try:
        root = loader.get_single_node()
        seen, stack = set(), [root] if root is not None else []
        while stack:
            node = stack.pop()
            if id(node) in seen:                          # an alias: the bomb is in the sharing, not the text
                raise yaml.constructor.ConstructorError(None, None, "YAML aliases (*name) are not accepted in "
                                                        "parameter files", node.start_mark)
            seen.add(id(node))
            if isinstance(node, yaml.SequenceNode):
                stack.extend(node.value)
            elif isinstance(node, yaml.MappingNode):
                stack.extend(n for pair in node.value for n in pair)
        return None if root is None else loader.construct_document(root)
    finally:
        loader.dispose()


BoundedLoader.add_implicit_resolver("tag:yaml.org,2002:float",
                                    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
                                    list("-+0123456789."))


def load_yaml(path: str | Path, what: str = "parameter file"):
    """The YAML document of ``path``, bounded as the module says; :class:`ParameterFileError` otherwise."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except FileNotFoundError:
        raise ParameterFileError(f"{what} not found: {path}") from None
    except (IsADirectoryError, PermissionError) as err:
        raise ParameterFileError(f"{what} {path} cannot be read ({type(err).__name__})") from None
    if len(raw) > MAX_BYTES:
        raise ParameterFileError(f"{path}: over {MAX_BYTES:,} bytes; a {what} is a few kilobytes")
    try:
        return _load(raw.decode("utf-8"))
    except UnicodeDecodeError as err:
        raise ParameterFileError(f"{path}: not UTF-8 text (byte {err.start:,})") from None
    except yaml.YAMLError as err:
        raise ParameterFileError(f"{path}: not valid YAML: {_yaml_error(err)}") from None
    except RecursionError:
        raise ParameterFileError(f"{path}: nested too deeply") from None


def _yaml_error(err: yaml.YAMLError) -> str:
    """What and where, on one line (PyYAML's own text spans several and repeats the offending line)."""
    if isinstance(err, yaml.MarkedYAMLError):
        mark = err.problem_mark or err.context_mark
        what = " ".join(str(part) for part in (err.context, err.problem) if part)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        return " ".join(what.split())[:200] + where
    return " ".join(str(err).split())[:200]


def read_parameter_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """Return ``{node_name: parameters}`` from a ROS 2 parameter file."""
    path = Path(path)
    document = load_yaml(path)
    if not isinstance(document, dict):
        raise ParameterFileError(f"{path}: expected a mapping of node names, got {type(document).__name__}")
    nodes: dict[str, dict[str, Any]] = {}
    for node, body in document.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ParameterFileError(f"{path}: node {quote(node)} has no 'ros__parameters' mapping")
        parameters = body["ros__parameters"]
        if not isinstance(parameters, dict):
            raise ParameterFileError(f"{path}: {quote(node)}.ros__parameters must be a mapping, got "
                                     f"{type(parameters).__name__}")
        bad = [k for k in parameters if not isinstance(k, str)]
        if bad:
            raise ParameterFileError(f"{path}: {quote(node)}: parameter names are strings, got {quote(bad[0])}")
        name = str(node).lstrip("/") if node != WILDCARD else WILDCARD
        if name in nodes:
            raise ParameterFileError(f"{path}: node {quote(node)} is given twice")
        nodes[name] = parameters
    return nodes


def node_parameters(path: str | Path, node: str) -> dict[str, Any]:
    """Parameters a node named ``node`` receives from ``path``: the wildcard section, then its own."""
    nodes = read_parameter_file(path)
    merged = dict(nodes.get(WILDCARD, {}))
    merged.update(nodes.get(node.lstrip("/"), {}))
    return merged
