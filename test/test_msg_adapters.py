"""The message shapes of msg_adapters serialise to exactly the CDR bytes of ROS 2 Jazzy, checked against the
independent ``rosbags`` typestore, and round-trip through cyclonedds' own deserialiser."""

import dataclasses

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from msg_adapters.builtin_interfaces import Duration, Time
from msg_adapters.diagnostic_msgs import DiagnosticArray, DiagnosticStatus, KeyValue
from msg_adapters.geometry_msgs import Point, Pose, PoseArray, PoseStamped, Quaternion, Vector3
from msg_adapters.nav_msgs import Path
from msg_adapters.sensor_msgs import BatteryState, CompressedImage
from msg_adapters import conversions as cv
from msg_adapters.std_msgs import (ColorRGBA, Float32MultiArray, Float64MultiArray, Header, Int32MultiArray,
                                   MultiArrayDimension, MultiArrayLayout, String)
from msg_adapters.visualization_msgs import Marker, MarkerArray, MeshFile, UVCoordinate
from messages_support import example_transition

STORE = get_typestore(Stores.ROS2_JAZZY)
HEADER = Header(Time(12, 500_000_000), "map")
POSE = Pose(Point(120.0, 200.0, 60.0), Quaternion(0.0, 0.0, 0.3826834, 0.9238795))

EXAMPLES = [
    Time(7, 3), Duration(1, 2), HEADER, ColorRGBA(0.1, 0.2, 0.3, 1.0), String("hover"),
    Float32MultiArray(MultiArrayLayout([MultiArrayDimension("devices", 6, 6)], 0), [21.5, -3.25, 15.0, 0, 1, 2]),
    Int32MultiArray(MultiArrayLayout([], 0), [3, -1, 4]),
    Float64MultiArray(MultiArrayLayout([MultiArrayDimension("slot=17", 1, 3), MultiArrayDimension("device", 3, 1)], 0),
                      [21.512345678901234, -3.25, 1e-300]),
    cv.device_array([15.000000000000002, 3000.0], 4), cv.uav_pose(120.0, 200.0, 60.0, 9, 1.0),
    cv.battery_state(71.5, 100.0, 9, 1.0), cv.device_poses(np.array([[12.5, 7.5], [402.5, 597.5]]), 3, 1.0),
    cv.preference_message([0.8, 0.2]), cv.json_message(slot=3, action=1, preference=[0.1, 0.9]), example_transition(),
    example_transition(slot=12, num_devices=6, preference=None),
    Vector3(1.0, 2.0, 3.0), POSE, PoseStamped(HEADER, POSE), PoseArray(HEADER, [POSE, Pose()]),
    BatteryState(HEADER, voltage=0.0, charge=71.5, capacity=100.0, percentage=0.715, power_supply_status=2,
                 present=True, cell_voltage=[3.7, 3.8], location="uav", serial_number="sim"),
    Path(HEADER, [PoseStamped(HEADER, POSE), PoseStamped(Header(Time(13, 0), "map"), Pose())]),
    DiagnosticArray(HEADER, [DiagnosticStatus(1, "policy", "refused preference", "uav0",
                                              [KeyValue("refused", "3"), KeyValue("step", "17")])]),
    MarkerArray([Marker(HEADER, "buildings", 4, Marker.CUBE, Marker.ADD, POSE, Vector3(50, 60, 35),
                        ColorRGBA(0.5, 0.5, 0.5, 0.8), Duration(0, 0), False, [Point(1, 2, 3)],
                        [ColorRGBA(1, 0, 0, 1)], "", CompressedImage(HEADER, "png", [1, 2, 3]),
                        [UVCoordinate(0.5, 0.25)], "device 3", "", MeshFile("m.stl", [9, 8]), True)]),
]


def ros_type(msg) -> str:
    package, _, _, name = msg.__idl_typename__.split("::")
    return f"{package}/msg/{name[:-1]}"


def to_rosbags(value, typename: str):
    """Our dataclass → the rosbags message of ``typename`` (same field names, numpy for numeric sequences)."""
    cls = STORE.types[typename]
    fields = STORE.fielddefs[typename][1]
    kwargs = {}
    for name, (node, spec) in fields:
        v = getattr(value, name)
        if node == 2:                                     # nested message
            kwargs[name] = to_rosbags(v, spec)
        elif node == 4:                                   # sequence
            (inner_node, inner), _ = spec
            if inner_node == 2:
                kwargs[name] = [to_rosbags(x, inner) for x in v]
            else:
                kwargs[name] = np.array(v, dtype={"float32": np.float32, "float64": np.float64, "int32": np.int32,
                                                  "uint8": np.uint8}[inner[0]])
        else:
            kwargs[name] = v
    return cls(**kwargs)


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda m: type(m).__name__)
def test_cdr_bytes_equal_jazzy(msg):
    typename = ros_type(msg)
    ours = msg.serialize()
    theirs = bytes(STORE.serialize_cdr(to_rosbags(msg, typename), typename))
    assert ours == theirs
    back = type(msg).deserialize(ours)
    assert type(back) is type(msg)
    assert dataclasses.fields(back) == dataclasses.fields(msg)
    assert back.serialize() == ours


def test_every_shape_is_final_and_named_the_ros_way():
    for msg in EXAMPLES:
        assert msg.__idl_typename__.count("::dds_::") == 1 and msg.__idl_typename__.endswith("_")
        assert ros_type(msg) in STORE.types


def test_time_conversion():
    t = Time.from_seconds(12.25)
    assert (t.sec, t.nanosec) == (12, 250_000_000) and t.seconds() == 12.25


def test_every_topic_type_of_the_graph_is_checked_here():
    from msg_adapters.topics import TOPICS
    checked = {type(m) for m in EXAMPLES}
    assert {spec.type for spec in TOPICS.values()} <= checked


def test_per_device_arrays_carry_their_slot_and_floats_bit_for_bit():
    values = [21.512345678901234, 0.1 + 0.2]
    msg = Float64MultiArray.deserialize(cv.device_array(values, 42).serialize())
    slot, back = cv.parse_device_array(msg, 2)
    assert slot == 42 and back.tolist() == values
    with pytest.raises(cv.MalformedMessage, match="holds 2 values, expected 6"):
        cv.parse_device_array(msg, 6)
    with pytest.raises(cv.MalformedMessage, match="slot"):
        cv.parse_device_array(Float64MultiArray(MultiArrayLayout(), [1.0]))


def test_transition_record_round_trips_bit_for_bit_and_names_its_fields():
    from msg_adapters.transition import parse_transition
    msg = example_transition(slot=12, num_devices=6)
    again = type(msg).deserialize(msg.serialize())
    tr = parse_transition(again)
    assert tr["slot"] == 12 and tr["action"] == 1 and tr["refused"] is True and tr["truncated"] is True
    assert tr["snr"][:2] == [15.000000000000002, -3.25] and tr["next_snr"][1] == 1e-300
    assert tr["mask"] == [1, 1, 0, 1, 1] and tr["preference"] == [0.1, 0.9]
    assert msg.layout.dim[0].label.startswith("slot mission step asked action refused timed_out collected "
                                              "collected_by_device:6 energy reward:2 mask:5")
    assert msg.layout.dim[0].size == len(msg.data) == 30 + 3 * 6
    assert parse_transition(example_transition(preference=None))["preference"] is None


@pytest.mark.parametrize("damage, match", [
    (lambda m: m.data.pop(), "numbers"),
    (lambda m: setattr(m.layout.dim[0], "label", "step mission"), "expected one dimension"),
    (lambda m: setattr(m.layout.dim[0], "label", m.layout.dim[0].label.replace("reward:2", "reward")),
     "not the 2-device layout"),
    (lambda m: setattr(m.layout.dim[0], "size", 7), "not the 2-device layout"),
])
def test_a_malformed_transition_record_is_refused_naming_the_fault(damage, match):
    from msg_adapters.transition import parse_transition
    msg = example_transition()
    damage(msg)
    with pytest.raises(cv.MalformedMessage, match=match):
        parse_transition(msg)


def test_encoded_transition_and_path_bytes_equal_the_serialisers():
    from msg_adapters.encoded import PathEncoder
    from msg_adapters.nav_msgs import Path as NavPath
    from msg_adapters.transition import encoded_transition, parse_transition
    for k, preference in ((2, (0.1, 0.9)), (6, None)):
        msg = example_transition(num_devices=k, preference=preference)
        fields = parse_transition(msg)
        assert encoded_transition(**fields).serialize() == msg.serialize()
    rng = np.random.default_rng(1)
    poses = [cv.uav_pose(*rng.uniform(0, 600, 2), 60.0, i, 1.0) for i in range(40)]
    encoder = PathEncoder()
    for n in (1, 2, 3, 17, 40):
        assert encoder.encode(poses[:n]).serialize() == NavPath(poses[n - 1].header, poses[:n]).serialize(), n
    other = poses[5:9]                                    # a new mission's path: the cache starts again
    assert encoder.encode(other).decode() == NavPath(other[-1].header, other)


@pytest.mark.parametrize("num_devices", [1, 6, 15, 16])
def test_cdr_templates_of_device_arrays_equal_the_serialiser_for_any_device_count_and_label_width(num_devices):
    """One-device arrays (a float handed to make), and counts whose one-digit slot sentinel also occurs inside
    the float sentinels (drawn again), both give serialize()'s bytes."""
    from msg_adapters.cdr_template import CdrTemplate
    rng = np.random.default_rng(num_devices)
    for digits in range(1, 8):
        template = CdrTemplate(lambda slot, values: cv.device_array(np.atleast_1d(values), int(slot)),
                               {"slot": ("digits", digits), "values": ("f8", num_devices)})
        slots = rng.integers(10 ** (digits - 1) if digits > 1 else 0, 10 ** digits, 5)
        values = rng.normal(size=(5, num_devices)) * 1e3
        rows = template.fill(5, slot=slots, values=values)
        for row, slot, v in zip(rows, slots, values):
            assert row.tobytes() == cv.device_array(v, int(slot)).serialize(), (digits, slot)
