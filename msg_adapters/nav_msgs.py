"""nav_msgs/msg: Path."""

from dataclasses import dataclass, field

from msg_adapters._idl import IdlStruct, dds_name, final, types
from msg_adapters.geometry_msgs import PoseStamped
from msg_adapters.std_msgs import Header


@dataclass
@final
class Path(IdlStruct, typename=dds_name("nav_msgs/msg/Path")):
    header: Header = field(default_factory=Header)
    poses: types.sequence[PoseStamped] = field(default_factory=list)
