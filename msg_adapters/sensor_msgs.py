"""sensor_msgs/msg: BatteryState, CompressedImage (a field of visualization_msgs/Marker in Jazzy)."""

from dataclasses import dataclass, field

from msg_adapters._idl import IdlStruct, dds_name, final, types
from msg_adapters.std_msgs import Header


@dataclass
@final
class BatteryState(IdlStruct, typename=dds_name("sensor_msgs/msg/BatteryState")):
    header: Header = field(default_factory=Header)
    voltage: types.float32 = 0.0
    temperature: types.float32 = 0.0
    current: types.float32 = 0.0
    charge: types.float32 = 0.0
    capacity: types.float32 = 0.0
    design_capacity: types.float32 = 0.0
    percentage: types.float32 = 0.0
    power_supply_status: types.uint8 = 0
    power_supply_health: types.uint8 = 0
    power_supply_technology: types.uint8 = 0
    present: bool = False
    cell_voltage: types.sequence[types.float32] = field(default_factory=list)
    cell_temperature: types.sequence[types.float32] = field(default_factory=list)
    location: str = ""
    serial_number: str = ""

    POWER_SUPPLY_STATUS_DISCHARGING = 2


@dataclass
@final
class CompressedImage(IdlStruct, typename=dds_name("sensor_msgs/msg/CompressedImage")):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: types.sequence[types.uint8] = field(default_factory=list)
