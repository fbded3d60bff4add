"""What every message module here shares: the IdlStruct base, the ``@final`` annotation and the DDS type
name ROS 2 gives a message (``pkg::msg::dds_::Type_``, DESIGN.md §6).

These modules must not use ``from __future__ import annotations``: cyclonedds reads the field types at class
creation, and string annotations would hide them.
"""

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl import types

__all__ = ["IdlStruct", "final", "types", "dds_name"]


def dds_name(ros_type: str) -> str:
    """``geometry_msgs/msg/PoseStamped`` → ``geometry_msgs::msg::dds_::PoseStamped_``."""
    package, kind, name = ros_type.split("/")
    return f"{package}::{kind}::dds_::{name}_"
