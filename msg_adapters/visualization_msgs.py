"""visualization_msgs/msg: Marker and MarkerArray in their Jazzy layout (texture, UV coordinates, mesh file)."""

from dataclasses import dataclass, field

from msg_adapters._idl import IdlStruct, dds_name, final, types
from msg_adapters.builtin_interfaces import Duration
from msg_adapters.geometry_msgs import Point, Pose, Vector3
from msg_adapters.sensor_msgs import CompressedImage
from msg_adapters.std_msgs import ColorRGBA, Header


@dataclass
@final
class UVCoordinate(IdlStruct, typename=dds_name("visualization_msgs/msg/UVCoordinate")):
    u: types.float32 = 0.0
    v: types.float32 = 0.0


@dataclass
@final
class MeshFile(IdlStruct, typename=dds_name("visualization_msgs/msg/MeshFile")):
    filename: str = ""
    data: types.sequence[types.uint8] = field(default_factory=list)


@dataclass
@final
class Marker(IdlStruct, typename=dds_name("visualization_msgs/msg/Marker")):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: types.int32 = 0
    type: types.int32 = 0
    action: types.int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: types.sequence[Point] = field(default_factory=list)
    colors: types.sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: types.sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False

    ARROW, CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST, CUBE_LIST, SPHERE_LIST, POINTS, TEXT_VIEW_FACING = range(10)
    ADD, DELETE, DELETEALL = 0, 2, 3


@dataclass
@final
class MarkerArray(IdlStruct, typename=dds_name("visualization_msgs/msg/MarkerArray")):
    markers: types.sequence[Marker] = field(default_factory=list)
