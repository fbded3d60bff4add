"""builtin_interfaces/msg: Time, Duration."""

from dataclasses import dataclass

from msg_adapters._idl import IdlStruct, dds_name, final, types


@dataclass
@final
class Time(IdlStruct, typename=dds_name("builtin_interfaces/msg/Time")):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0

    @classmethod
    def from_seconds(cls, t: float) -> "Time":
        sec = int(t // 1)
        return cls(sec, int(round((t - sec) * 1e9)))

    def seconds(self) -> float:
        return self.sec + self.nanosec * 1e-9


@dataclass
@final
class Duration(IdlStruct, typename=dds_name("builtin_interfaces/msg/Duration")):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0
