"""geometry_msgs/msg: Point, Quaternion, Pose, PoseStamped, PoseArray, Vector3."""

from dataclasses import dataclass, field

from msg_adapters._idl import IdlStruct, dds_name, final, types
from msg_adapters.std_msgs import Header


@dataclass
@final
class Point(IdlStruct, typename=dds_name("geometry_msgs/msg/Point")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
@final
class Vector3(IdlStruct, typename=dds_name("geometry_msgs/msg/Vector3")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
@final
class Quaternion(IdlStruct, typename=dds_name("geometry_msgs/msg/Quaternion")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0
    w: types.float64 = 1.0


@dataclass
@final
class Pose(IdlStruct, typename=dds_name("geometry_msgs/msg/Pose")):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
@final
class PoseStamped(IdlStruct, typename=dds_name("geometry_msgs/msg/PoseStamped")):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
@final
class PoseArray(IdlStruct, typename=dds_name("geometry_msgs/msg/PoseArray")):
    header: Header = field(default_factory=Header)
    poses: types.sequence[Pose] = field(default_factory=list)
