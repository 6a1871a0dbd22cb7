"""The hand-written CDR reader of the bag tools against rosbags' independent CDR encoder and decoder, without ROS.

Messages with awkward shapes (empty arrays, names whose lengths break the 4- and 8-byte
alignment, non-ASCII names, points of several widths) are serialized by rosbags and read back
by ``bags.cdr_messages``: every field equals what rosbags decodes. Bytes that are no such
message (cut short at every length, big-endian) are refused with CdrError naming the type.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from adaptive_force_control_ros.bags.cdr_messages import CdrError, clock_ns, decoder

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types


def header(sec: int, nanosec: int, frame_id: str) -> Any:
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame_id)


def joint_state(names: list[str], position: list[float], velocity: list[float], effort: list[float]) -> Any:
    return T["sensor_msgs/msg/JointState"](
        header=header(12, 345_678_901, "base"),
        name=names,
        position=np.array(position, dtype=float),
        velocity=np.array(velocity, dtype=float),
        effort=np.array(effort, dtype=float),
    )


def wrench(frame_id: str) -> Any:
    vector = T["geometry_msgs/msg/Vector3"]
    return T["geometry_msgs/msg/WrenchStamped"](
        header=header(-3, 999_999_999, frame_id),
        wrench=T["geometry_msgs/msg/Wrench"](
            force=vector(x=-15.25, y=0.5, z=1e-300), torque=vector(x=1.0, y=-2.0, z=3.0)
        ),
    )


def trajectory(widths: list[int], alternate: bool = True) -> Any:
    """Points of the given widths (with ``alternate``, every other point has no accelerations)."""
    point = T["trajectory_msgs/msg/JointTrajectoryPoint"]
    duration = T["builtin_interfaces/msg/Duration"]
    points = [
        point(
            positions=np.arange(width, dtype=float) + index,
            velocities=np.full(width, 0.5 * index),
            accelerations=np.zeros(0) if alternate and index % 2 == 0 else np.full(width, -0.25 * index),
            effort=-np.arange(width, dtype=float),
            time_from_start=duration(sec=index, nanosec=5_000_000 * index),
        )
        for index, width in enumerate(widths)
    ]
    return T["trajectory_msgs/msg/JointTrajectory"](
        header=header(7, 1, "task"), joint_names=["x", "y_long_name", "lambda"], points=points
    )


CASES = {
    "clock": (
        "rosgraph_msgs/msg/Clock",
        T["rosgraph_msgs/msg/Clock"](clock=T["builtin_interfaces/msg/Time"](sec=-2, nanosec=5)),
    ),
    "joint state": ("sensor_msgs/msg/JointState", joint_state(["joint1", "joint2"], [0.7, -0.9], [0.1, 0.2], [])),
    "odd names": ("sensor_msgs/msg/JointState", joint_state(["a", "bcd", "éèà", ""], [1, 2, 3, 4], [], [5, 6, 7, 8])),
    "empty state": ("sensor_msgs/msg/JointState", joint_state([], [], [], [])),
    "wrench": ("geometry_msgs/msg/WrenchStamped", wrench("tool0")),
    "wrench, aligned frame": ("geometry_msgs/msg/WrenchStamped", wrench("ft")),
    "trajectory": ("trajectory_msgs/msg/JointTrajectory", trajectory([3, 3, 3, 1, 0, 3])),
    "no point": ("trajectory_msgs/msg/JointTrajectory", trajectory([])),
    # points of one shape are unpacked in groups: 8-byte points, 4-byte-aligned ones in pairs, a shape change
    "uniform points, widths 2": ("trajectory_msgs/msg/JointTrajectory", trajectory([2] * 9 + [3] + [2] * 4, False)),
    "uniform points, widths 3": ("trajectory_msgs/msg/JointTrajectory", trajectory([3] * 8, False)),
    "uniform points, widths 1, 0": ("trajectory_msgs/msg/JointTrajectory", trajectory([1] * 7 + [0] * 3, False)),
}


def assert_same(read: Any, expected: Any, where: str) -> None:
    """Every field of rosbags' message equals the reader's, recursively (arrays element by element)."""
    if hasattr(expected, "__msgtype__"):
        for name in expected.__dataclass_fields__:
            if name != "__msgtype__":
                assert_same(getattr(read, name), getattr(expected, name), f"{where}.{name}")
    elif isinstance(expected, (list, tuple, np.ndarray)):
        assert len(read) == len(expected), where
        for index, (a, b) in enumerate(zip(read, expected, strict=True)):
            assert_same(a, b, f"{where}[{index}]")
    else:
        assert read == expected and type(read) is type(expected.item() if hasattr(expected, "item") else expected), (
            f"{where}: {read!r} != {expected!r}"
        )


@pytest.mark.parametrize("case", CASES)
def test_the_reader_gives_every_field_rosbags_decodes(case: str) -> None:
    type_name, message = CASES[case]
    data = bytes(STORE.serialize_cdr(message, type_name))
    read = decoder(type_name)(data)
    assert_same(read, STORE.deserialize_cdr(data, type_name), type_name)


def test_the_clock_time_in_ns_is_the_messages_seconds_and_nanoseconds() -> None:
    time = T["builtin_interfaces/msg/Time"]
    for sec, nanosec in ((0, 0), (12, 345_678_901), (2**31 - 1, 999_999_999)):
        data = bytes(
            STORE.serialize_cdr(
                T["rosgraph_msgs/msg/Clock"](clock=time(sec=sec, nanosec=nanosec)), "rosgraph_msgs/msg/Clock"
            )
        )
        assert clock_ns(data) == sec * 10**9 + nanosec
    with pytest.raises(CdrError, match="Clock"):
        clock_ns(data[:9])


def test_a_repeated_name_sequence_is_read_again_when_its_bytes_change() -> None:
    """The names read last are reused only for equal bytes: a changed name in the same place is read."""
    read = decoder("sensor_msgs/msg/JointState")
    first = bytes(STORE.serialize_cdr(joint_state(["q1", "q2"], [1, 2], [3, 4], []), "sensor_msgs/msg/JointState"))
    second = bytes(STORE.serialize_cdr(joint_state(["q1", "q3"], [1, 2], [3, 4], []), "sensor_msgs/msg/JointState"))
    assert [read(data).name for data in (first, second, first)] == [("q1", "q2"), ("q1", "q3"), ("q1", "q2")]


@pytest.mark.parametrize("case", ["clock", "joint state", "wrench", "trajectory"])
def test_bytes_cut_short_or_big_endian_are_refused_naming_the_type(case: str) -> None:
    type_name, message = CASES[case]
    data = bytes(STORE.serialize_cdr(message, type_name))
    read = decoder(type_name)
    for length in range(len(data) - 1):
        try:
            read(data[:length])
        except CdrError as error:
            assert type_name in str(error)
        else:  # only the trailing alignment padding may be missing
            assert data[length:].strip(b"\x00") == b"", f"{length} of {len(data)} bytes read without complaint"
    with pytest.raises(CdrError, match="little-endian"):
        read(bytes(STORE.serialize_cdr(message, type_name, little_endian=False)))


def test_other_types_are_decoded_from_the_bags_schema() -> None:
    """A type without a hand-written reader is decoded by the decoder generated from its ros2msg schema."""
    name = "example_msgs/msg/Sample"
    definition = "int32 count\nstring label\nfloat64[] values\nbuiltin_interfaces/Time stamp\n"
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(definition, name))
    sample = store.types[name](
        count=-7, label="ok", values=np.array([0.04, 0.5]), stamp=store.types["builtin_interfaces/msg/Time"](3, 4)
    )
    data = bytes(store.serialize_cdr(sample, name))
    schema = definition + "=" * 80 + "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
    read = decoder(name, "ros2msg", schema.encode())(data)
    assert (read.count, read.label, list(read.values), read.stamp.sec, read.stamp.nanosec) == (
        -7,
        "ok",
        [0.04, 0.5],
        3,
        4,
    )
    with pytest.raises(CdrError, match=f"no reader for {name}"):
        decoder(name)
    with pytest.raises(CdrError, match=f"not a valid CDR {name}"):
        decoder(name, "ros2msg", schema.encode())(data[:9])
