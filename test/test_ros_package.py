"""The ament_python package: its manifest, entry points and launch file, and the ROS linters where ament exists.

The ROS linter tests (copyright, flake8, pep257) need ament, which this project's machines do not have: they
skip with that reason and run under a sourced ROS 2 (``colcon test``). The rclpy runtime test likewise needs rclpy.
"""

import ast
import configparser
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


def test_entry_points_resolve():
    from uav_morl.runtime import main
    for node in NODES:
        assert callable(getattr(main, node))


@pytest.mark.parametrize("linter", ["copyright", "flake8", "pep257"])
def test_ros_linters(linter):
    module = pytest.importorskip(f"ament_{linter}.main", reason=f"ament_{linter} is absent (no ROS 2 here)")
    assert module.main(argv=[str(ROOT / "uav_morl"), str(ROOT / "launch")]) == 0


def test_rclpy_runtime_maps_every_topic_type_to_its_ros_class():
    pytest.importorskip("rclpy", reason="rclpy is absent (ROS 2 is not installed on this machine)")
    from msg_adapters.topics import TOPICS
    from uav_morl.runtime.ros import ros_message_class
    for spec in TOPICS.values():
        cls = ros_message_class(spec.type)
        from rclpy.serialization import deserialize_message, serialize_message
        assert serialize_message(deserialize_message(spec.type().serialize(), cls)) == spec.type().serialize()
