"""ROS message shapes without ROS: IdlStructs mirroring common_interfaces, their ros2msg schema text, and the
conversions between messages and the simulator's numpy state (DESIGN.md §6, §9). Filled by the node-graph work
(issue 5); nothing imports it yet."""
