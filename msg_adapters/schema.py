"""The ``ros2msg`` schema text of a message shape, as rosbag2 writes it into MCAP (DESIGN.md §7).

The root type's definition, then for every nested type (each once, in order of first use) a line of 80 ``=``,
``MSG: pkg/Type`` and its definition. Generated from the IdlStruct's own fields, so it cannot drift from the
CDR layout. Constants (``uint8 POWER_SUPPLY_STATUS_DISCHARGING=2`` …) are not repeated: readers decode by the
field list alone.
"""

import typing

from cyclonedds.idl import IdlStruct

_SEPARATOR = "=" * 80


def ros_name(cls: type) -> str:
    """``geometry_msgs::msg::dds_::PoseStamped_`` → ``geometry_msgs/msg/PoseStamped``."""
    package, kind, _, name = cls.__idl_typename__.split("::")
    return f"{package}/{kind}/{name.rstrip('_')}"


def _short(cls: type) -> str:
    package, _, name = ros_name(cls).split("/")
    return f"{package}/{name}"


def _field(annotation) -> tuple[str, type | None]:
    """(ROS field type, the nested IdlStruct or None) of one annotation."""
    if isinstance(annotation, type) and issubclass(annotation, IdlStruct):
        return _short(annotation), annotation
    if annotation is str:
        return "string", None
    if annotation is bool:
        return "bool", None
    if typing.get_origin(annotation) is typing.Annotated:
        base, meta = typing.get_args(annotation)
        if isinstance(meta, str):
            return meta, None                                    # float64, int32, uint8, byte, ...
        inner = typing.get_args(base)[0]                          # sequence[X]: Sequence[X]
        inner_type, nested = _field(inner)
        return f"{inner_type}[]", nested
    raise TypeError(f"no ROS field type for annotation {annotation!r}")


def definition(cls: type) -> tuple[str, list[type]]:
    lines, nested = [], []
    for name, annotation in typing.get_type_hints(cls, include_extras=True).items():
        ros_type, inner = _field(annotation)
        lines.append(f"{ros_type} {name}")
        if inner is not None:
            nested.append(inner)
    return "\n".join(lines) + "\n", nested


def ros2msg(cls: type) -> str:
    root, pending = definition(cls)
    parts, seen = [root], set()
    while pending:
        current = pending.pop(0)
        if current in seen:
            continue
        seen.add(current)
        text, more = definition(current)
        parts.append(f"{_SEPARATOR}\nMSG: {_short(current)}\n{text}")
        pending.extend(more)
    return "".join(parts)
