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

from adaptive_force_control.trajectories.reference_trajectory import TrajectoryError
from adaptive_force_control_ros.bags.cdr_messages import CdrError, clock_ns, decoder, uniform_trajectory
from adaptive_force_control_ros.interface.message_values import reference_from_cdr, reference_from_message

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


def uniform(width: int, points: int, frame_id: str, names: list[str] | None = None) -> Any:
    """A trajectory whose points all have ``width`` values in each array (a /reference message's shape)."""
    point = T["trajectory_msgs/msg/JointTrajectoryPoint"]
    duration = T["builtin_interfaces/msg/Duration"]
    rows = np.random.default_rng(width * 100 + points).normal(size=(points, 4, width))
    return T["trajectory_msgs/msg/JointTrajectory"](
        header=header(3, 250_000_000, frame_id),
        joint_names=names if names is not None else [f"c{i}" * (i + 1) for i in range(width)],
        points=[
            point(*rows[index], time_from_start=duration(sec=index // 3 - 1, nanosec=333_000_000 * (index % 3)))
            for index in range(points)
        ],
    )


# frame ids of every length modulo 8 move the points' alignment; widths 1-3, one point and many
@pytest.mark.parametrize("frame_id", ["", "a", "ab", "abc", "abcd", "abcde", "abcdef", "abcdefg"])
@pytest.mark.parametrize("width, points", [(1, 1), (2, 7), (3, 40), (2, 1001)])
def test_uniform_points_are_read_as_the_arrays_rosbags_decodes(frame_id: str, width: int, points: int) -> None:
    message = uniform(width, points, frame_id)
    data = bytes(STORE.serialize_cdr(message, "trajectory_msgs/msg/JointTrajectory"))
    read = uniform_trajectory(data, {})
    assert read is not None
    assert read.header.stamp == (3, 250_000_000) and read.header.frame_id == frame_id
    assert read.joint_names == tuple(message.joint_names)
    for name in ("positions", "velocities", "accelerations", "effort"):
        np.testing.assert_array_equal(getattr(read, name), [getattr(p, name) for p in message.points])
    expected_times = [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in message.points]
    assert read.time_from_start_ns.tolist() == expected_times


def test_points_of_another_shape_are_not_read_as_uniform() -> None:
    for case in ("trajectory", "no point", "uniform points, widths 2", "uniform points, widths 1, 0"):
        type_name, message = CASES[case]
        assert uniform_trajectory(bytes(STORE.serialize_cdr(message, type_name)), {}) is None, case
    # every point as wide as the names but one: its count differs, in any of the four arrays
    for field in ("positions", "velocities", "accelerations", "effort"):
        message = uniform(2, 6, "task")
        setattr(message.points[4], field, np.zeros(3))
        assert (
            uniform_trajectory(bytes(STORE.serialize_cdr(message, "trajectory_msgs/msg/JointTrajectory")), {}) is None
        )


def test_a_reference_from_its_bytes_is_the_reference_from_the_decoded_message() -> None:
    """reference_from_cdr (uniform points as arrays) against reference_from_message on the message rosbags
    decodes, also for messages that are not uniform: the same trajectory, or the same error."""
    constraints, motions = ["c0"], ["c1c1", "c2c2c2"]
    messages = {
        "uniform": uniform(3, 201, "task"),
        "task names reordered": uniform(3, 5, "", ["c2c2c2", "c0", "c1c1"]),
        "extra name": uniform(4, 5, "x", ["c0", "c1c1", "extra", "c2c2c2"]),
        "missing name": uniform(2, 5, "x", ["c0", "c1c1"]),
        "one point short": uniform(3, 5, "task"),
        "times not increasing": uniform(3, 5, "task"),
    }
    messages["one point short"].points[3].effort = np.zeros(2)
    messages["times not increasing"].points[2].time_from_start = (
        messages["times not increasing"].points[1].time_from_start
    )
    for case, message in messages.items():
        data = bytes(STORE.serialize_cdr(message, "trajectory_msgs/msg/JointTrajectory"))
        decoded = STORE.deserialize_cdr(data, "trajectory_msgs/msg/JointTrajectory")
        outcomes = []
        for convert in (
            lambda data=data: reference_from_cdr(data, constraints, motions, {}),
            lambda decoded=decoded: reference_from_message(decoded, constraints, motions),
        ):
            try:
                outcomes.append(convert())
            except TrajectoryError as error:
                outcomes.append(str(error))
        ours, theirs = outcomes
        if isinstance(theirs, str):
            assert ours == theirs, case
            continue
        assert ours.start_ns == theirs.start_ns and ours.times_ns == theirs.times_ns, case
        for name in ("motion", "motion_velocity", "motion_acceleration", "normal_force"):
            np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name), err_msg=case)


def test_bytes_that_are_no_trajectory_are_a_trajectory_error() -> None:
    data = bytes(STORE.serialize_cdr(uniform(2, 3, "task"), "trajectory_msgs/msg/JointTrajectory"))
    for bad in (data[:30], b"\x00\x00\x00\x00" + data[4:], b""):
        with pytest.raises(TrajectoryError, match="no valid CDR trajectory_msgs/JointTrajectory"):
            reference_from_cdr(bad, ["c0"], ["c1c1"], {})
