"""``ros2 launch uav_morl mission.launch.py [params:=...] [policy:=naive] [seed:=...]``: the four nodes under ROS 2.

Every node reads ``params/mission.yaml`` (installed in the package's share folder); ``policy``, ``seed`` and
``missions`` override it from the command line.

Each node is named in the root namespace (``namespace="/"``): launch_ros then writes a node's override dictionary
under its own name, after ``mission.yaml``, so that it wins. Without a namespace it is written under ``/**``, and
rcl lets a node's own section of a parameter file beat ``/**`` whatever the order: the overrides would be ignored.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("uav_morl")
    params = LaunchConfiguration("params")
    arguments = [
        DeclareLaunchArgument("params", default_value=os.path.join(share, "params", "mission.yaml")),
        DeclareLaunchArgument("policy", default_value="policies/mosac_tau/policy.pt"),
        DeclareLaunchArgument("seed", default_value="1000000"),
        DeclareLaunchArgument("missions", default_value="1"),
    ]
    sim = Node(package="uav_morl", executable="sim_node", name="sim_node", namespace="/", output="screen",
               parameters=[params, {"seed": LaunchConfiguration("seed"), "missions": LaunchConfiguration("missions")}])
    others = [Node(package="uav_morl", executable=name, name=name, namespace="/", output="screen",
                   parameters=[params])
              for name in ("device_node", "scheduler_node")]
    policy = Node(package="uav_morl", executable="policy_node", name="policy_node", namespace="/", output="screen",
                  parameters=[params, {"policy": LaunchConfiguration("policy")}])
    # the graph ends with the simulator's last mission
    on_done = RegisterEventHandler(OnProcessExit(target_action=sim, on_exit=[EmitEvent(event=Shutdown())]))
    return LaunchDescription(arguments + others + [policy, sim, on_done])
