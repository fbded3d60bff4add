"""diagnostic_msgs/msg: KeyValue, DiagnosticStatus, DiagnosticArray (``/mission/status``)."""

from dataclasses import dataclass, field

from msg_adapters._idl import IdlStruct, dds_name, final, types
from msg_adapters.std_msgs import Header


@dataclass
@final
class KeyValue(IdlStruct, typename=dds_name("diagnostic_msgs/msg/KeyValue")):
    key: str = ""
    value: str = ""


@dataclass
@final
class DiagnosticStatus(IdlStruct, typename=dds_name("diagnostic_msgs/msg/DiagnosticStatus")):
    level: types.byte = 0          # ROS 'byte' is a DDS octet
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: types.sequence[KeyValue] = field(default_factory=list)

    OK, WARN, ERROR, STALE = 0, 1, 2, 3


@dataclass
@final
class DiagnosticArray(IdlStruct, typename=dds_name("diagnostic_msgs/msg/DiagnosticArray")):
    header: Header = field(default_factory=Header)
    status: types.sequence[DiagnosticStatus] = field(default_factory=list)
