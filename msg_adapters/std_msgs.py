"""std_msgs/msg: Header (no seq in ROS 2), ColorRGBA, String and the multi-arrays used on the graph's topics."""

from dataclasses import dataclass, field

from msg_adapters._idl import IdlStruct, dds_name, final, types
from msg_adapters.builtin_interfaces import Time


@dataclass
@final
class Header(IdlStruct, typename=dds_name("std_msgs/msg/Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
@final
class ColorRGBA(IdlStruct, typename=dds_name("std_msgs/msg/ColorRGBA")):
    r: types.float32 = 0.0
    g: types.float32 = 0.0
    b: types.float32 = 0.0
    a: types.float32 = 0.0


@dataclass
@final
class String(IdlStruct, typename=dds_name("std_msgs/msg/String")):
    data: str = ""


@dataclass
@final
class MultiArrayDimension(IdlStruct, typename=dds_name("std_msgs/msg/MultiArrayDimension")):
    label: str = ""
    size: types.uint32 = 0
    stride: types.uint32 = 0


@dataclass
@final
class MultiArrayLayout(IdlStruct, typename=dds_name("std_msgs/msg/MultiArrayLayout")):
    dim: types.sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: types.uint32 = 0


@dataclass
@final
class Float32MultiArray(IdlStruct, typename=dds_name("std_msgs/msg/Float32MultiArray")):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: types.sequence[types.float32] = field(default_factory=list)


@dataclass
@final
class Int32MultiArray(IdlStruct, typename=dds_name("std_msgs/msg/Int32MultiArray")):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: types.sequence[types.int32] = field(default_factory=list)


@dataclass
@final
class Float64MultiArray(IdlStruct, typename=dds_name("std_msgs/msg/Float64MultiArray")):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: types.sequence[types.float64] = field(default_factory=list)
