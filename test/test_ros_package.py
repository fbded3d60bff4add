"""The ament_python package: its manifest, entry points and launch file, and the ROS linters.

The linters are ament's own (``ament_flake8``, ``ament_pep257``, wheels of the ``ros`` extra), run on the ROS
package's runtime surface: the runtimes, the nodes, the launch file. ``ament_copyright`` is not run: it has no wheel
on the package registry, and the project's files carry no copyright header for it to find (``colcon test`` on a
ROS machine would run it). Where the ``ros`` extra is not installed these tests skip, except under CI.
"""

import ast
import configparser
import importlib
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NODES = ("sim_node", "device_node", "scheduler_node", "policy_node")


def test_package_xml_is_format_3_with_the_runtime_dependencies():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == "uav_morl"
    depends = {e.text for e in root.findall("exec_depend")}
    assert {"rclpy", "launch", "launch_ros", "std_msgs", "geometry_msgs", "sensor_msgs", "nav_msgs",
            "diagnostic_msgs", "visualization_msgs"} <= depends
    assert root.find("export/build_type").text == "ament_python"


def test_setup_declares_the_four_nodes_and_installs_launch_and_params():
    source = (ROOT / "setup.py").read_text()
    for node in NODES:
        assert f'"{node} = uav_morl.runtime.main:{node}"' in source
    for path in ('"launch/*.py"', '"params/*.yaml"', "resource/"):
        assert path in source
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    assert cfg["develop"]["script_dir"] == "$base/lib/uav_morl"
    assert cfg["install"]["install_scripts"] == "$base/lib/uav_morl"
    assert (ROOT / "resource" / "uav_morl").exists()


def test_the_launch_file_starts_the_four_nodes_with_mission_yaml():
    tree = ast.parse((ROOT / "launch" / "mission.launch.py").read_text())
    names = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}
    assert set(NODES) <= names and "mission.yaml" in names
    assert any(isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description" for n in tree.body)
    nodes = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "Node"]
    # a node in the root namespace gets its override dictionary under its own name, which beats mission.yaml
    assert nodes and all(any(k.arg == "namespace" and k.value.value == "/" for k in n.keywords) for n in nodes)


@pytest.mark.parametrize("node", NODES + ("recorder_node", "rerun_node"))
def test_each_entry_point_refuses_a_parameter_of_the_wrong_type_on_one_line(node, monkeypatch, capsys):
    """The console scripts ``ros2 run`` starts: each reads its arguments, and a parameter of the wrong type ends it
    before the node is built, with one line naming the node, the key and the value, exit status 2, under either
    runtime."""
    from uav_morl.runtime import main
    for runtime in ("dds", "rclpy") if _has("rclpy") else ("dds",):
        monkeypatch.setattr("sys.argv", [node, "--runtime", runtime, "-p", "scenario:=[1, 2]"])
        assert getattr(main, node)() == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"[{node}]: cannot start:" in err and "scenario" in err, err
    # the policy node's entry leaves numba on in a process that has it loaded (this one): turned off here, the next
    # kernel this process compiles would fail
    import os
    assert os.environ.get("NUMBA_DISABLE_JIT") != "1"


@pytest.mark.parametrize("linter", ["flake8", "pep257"])
def test_ros_linters(linter):
    module = _require(f"ament_{linter}.main")
    paths = [str(ROOT / "uav_morl" / "runtime"), str(ROOT / "uav_morl" / "nodes"), str(ROOT / "launch")]
    # the project's conventions where they differ from ament's: 120 columns; a docstring's summary on its first
    # line (ament ignores D212, which is that rule, and checks D213, its opposite), a summary that may run on over
    # two lines, straight into the text, and end in a colon (D205, D400, D415), closing quotes on the last line
    # of text (D209), a summary that describes rather than commands (D401)
    options = {"flake8": ["--linelength", "120"],
               "pep257": ["--add-ignore", "D205", "D209", "D213", "D400", "D401", "D415"]}
    assert module.main(argv=paths + options[linter]) == 0


def _has(module: str) -> bool:
    try:
        __import__(module)
    except ImportError:
        return False
    return True


def _require(module: str):
    """The ``ros`` extra's module; absent, skip, but fail under CI, which installs it."""
    if os.environ.get("CI"):
        return importlib.import_module(module)
    return pytest.importorskip(module, reason=f"{module} is absent: pip install '.[ros]'")


def test_rclpy_reads_and_writes_the_bytes_of_every_topic_as_the_runtimes_do():
    """The rclpy runtime hands rclpy the IdlStructs' CDR bytes and takes rclpy's bytes back: rclpy's own message
    classes decode them to the same message, and ours decode rclpy's re-encoding (which differs only in padding
    bytes, which CDR leaves unspecified) to the one we started from."""
    _require("rclpy")
    from rclpy.serialization import deserialize_message, serialize_message

    from msg_adapters import conversions as cv
    from msg_adapters.topics import CHANNEL_SNR, PREFERENCE, TOPICS, UAV_POSE
    from uav_morl.runtime.ros import ros_message_class
    samples = {topic: spec.type() for topic, spec in TOPICS.items()}
    samples.update({UAV_POSE: cv.uav_pose(120.0, 40.0, 60.0, 17, 1.0), CHANNEL_SNR: cv.device_array([3.5, -2.25], 17),
                    PREFERENCE: cv.preference_message([0.75, 0.25])})     # float32 values
    for topic, msg in samples.items():
        cls = ros_message_class(TOPICS[topic].type)
        theirs = deserialize_message(msg.serialize(), cls)
        assert type(msg).deserialize(serialize_message(theirs)) == msg, topic
    pose = deserialize_message(samples[UAV_POSE].serialize(), ros_message_class(TOPICS[UAV_POSE].type))
    assert (pose.pose.position.x, pose.header.stamp.sec, pose.header.frame_id) == (120.0, 17, "map")


class _Timer:
    """rclpy's timer as the runtime uses it: a period, reset (re-armed from now), cancel."""

    def __init__(self):
        self.timer_period_ns, self.resets, self.cancelled = None, [], False

    def reset(self):
        self.resets.append(self.timer_period_ns)

    def cancel(self):
        self.cancelled = True


def test_the_rclpy_runtime_re_arms_its_tick_timer_only_for_a_sooner_tick(monkeypatch):
    """Each message ends in a tick; re-arming the timer then costs the executor a wake-up of its timer thread. The
    timer is re-armed when the node asks for a tick sooner than the one armed, and after it fired; a later tick
    asked for leaves it armed (it fires early, the node is ticked and asks again)."""
    from rclpy.task import Future

    from uav_morl.nodes.node import Node
    from uav_morl.runtime import ros as runtime_ros

    class Asks(Node):
        def __init__(self):
            self.delays = []

        def tick(self, now):
            return self.delays.pop(0)

    clock = [100.0]
    monkeypatch.setattr(runtime_ros.time, "monotonic", lambda: clock[0])
    rt = runtime_ros.RclpyRuntime.__new__(runtime_ros.RclpyRuntime)
    rt.node, rt.timer, rt.done, rt.armed_for = Asks(), _Timer(), Future(), None
    rt.node.delays = [1.0, 1.0, 0.2, 0.5, 0.3]
    rt._tick()                                  # armed for 101.0
    clock[0] = 100.1
    rt._tick()                                  # 101.1: later, the timer stands
    clock[0] = 100.2
    rt._tick()                                  # 100.4: sooner, re-armed
    clock[0] = 100.3
    rt._tick()                                  # 100.8: later, stands
    clock[0] = 100.4
    rt._on_timer()                              # fired: re-armed for 100.7
    assert rt.timer.resets == [1_000_000_000, 200_000_000, 300_000_000]
    assert rt.armed_for == pytest.approx(100.7)
