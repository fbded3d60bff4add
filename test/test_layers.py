"""Layers import one way: every import in the package, function-local ones included, points down the stack.

The stack, bottom first (a layer may import itself and anything below it):

    msg_adapters       ROS message shapes, the wire table of topics, conversions
    base               uav_morl.scenario, uav_morl.ros_params, uav_morl.console
    sim                the simulator
    evaluation         the protocol: metrics, fronts over W_test, report files, figures
    bags               MCAP on disk
    learn | references peers: the learner and what it is measured against; neither imports the other
    rerun              Rerun recordings
    nodes              node logic, node parameters, the node factory
    runtime            middleware bindings and the launcher
    drivers            top-level jobs (demo, compare, collect, averaging, selection, reports)
    cli                ``uav-morl``
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

STACK = [
    {"msg_adapters"},
    {"uav_morl", "uav_morl.scenario", "uav_morl.ros_params", "uav_morl.console"},
    {"uav_morl.sim"},
    {"uav_morl.evaluation"},
    {"uav_morl.bags"},
    {"uav_morl.learn", "uav_morl.references"},
    {"uav_morl.rerun"},
    {"uav_morl.nodes"},
    {"uav_morl.runtime"},
    {"uav_morl.drivers"},
    {"uav_morl.cli"},
]
#: Members of one layer that must not import each other.
PEERS = {"uav_morl.learn", "uav_morl.references"}


def unit_of(module: str) -> str:
    """The layer member a dotted module name belongs to (the longest prefix that is a member)."""
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        name = ".".join(parts[:n])
        if name == "uav_morl" and module != "uav_morl":
            break                              # the bare package is a member only as its own __init__
        if any(name in layer for layer in STACK):
            return name
    raise KeyError(module)


def level(unit: str) -> int:
    return next(i for i, layer in enumerate(STACK) if unit in layer)


def source_files():
    for package in ("uav_morl", "msg_adapters"):
        yield from sorted((ROOT / package).rglob("*.py"))


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_imports(path: Path):
    """(line, imported module) for every import of the project's own modules in a file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        else:
            continue
        for name in names:
            if name.split(".")[0] in ("uav_morl", "msg_adapters"):
                yield node.lineno, name


def upward_imports() -> list[str]:
    found, seen = [], set()
    for path in source_files():
        here = unit_of(module_name(path))
        for line, target in project_imports(path):
            try:
                there = unit_of(target)
            except KeyError:
                continue                       # `from uav_morl.sim import city` names a module, checked as sim
            if there == here:
                continue                       # a package's own modules
            upward = level(there) > level(here) or (level(there) == level(here) and {here, there} <= PEERS)
            if upward and (path, line, there) not in seen:
                seen.add((path, line, there))
                found.append(f"{path.relative_to(ROOT)}:{line}: {here} imports {target} ({there} is "
                             f"{'a peer' if level(there) == level(here) else 'above it'})")
    return found


def test_every_import_points_down_the_stack():
    upward = upward_imports()
    assert not upward, "imports that run upward:\n" + "\n".join(upward)


def test_every_source_file_belongs_to_a_layer():
    for path in source_files():
        unit_of(module_name(path))             # raises KeyError naming an unplaced module


@pytest.mark.parametrize("here, imported, upward", [
    ("uav_morl.sim.env", "uav_morl.learn.mosac", True),
    ("uav_morl.learn.trainer", "uav_morl.references.planner", True),
    ("uav_morl.references.naive", "uav_morl.evaluation.fronts", False),
    ("uav_morl.runtime.dds", "msg_adapters.topics", False),
])
def test_the_rule_itself_tells_up_from_down(here, imported, upward):
    a, b = unit_of(here), unit_of(imported)
    assert (level(b) > level(a) or (level(a) == level(b) and {a, b} <= PEERS)) is upward
