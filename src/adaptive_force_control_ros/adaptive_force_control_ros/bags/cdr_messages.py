"""Messages decoded from a bag's CDR bytes without ROS: a hand-written reader for the loop's types.

The offline tools decode tens of thousands of sensor_msgs/JointState, geometry_msgs/WrenchStamped
and trajectory_msgs/JointTrajectory messages, and the recorder the time of each rosgraph_msgs/Clock.
Generic decoders cost 15-40 µs for each here (rclpy's ``deserialize_message``, whose message
classes check every field they are given, as much as mcap_ros2's, generated from the schema);
these readers unpack the fields with ``struct`` in a few µs and give NamedTuples with the
messages' field names (arrays as tuples), which the conversions of ``interface.message_values``
read as they read rclpy's messages. Any other type is decoded by mcap_ros2's decoder generated
from the bag's ``ros2msg`` schema.

CDR as ROS 2 writes it (XCDR1, little endian): a 4-byte encapsulation header, then the fields
in order, each aligned to its size counted from the end of that header; a string is a uint32
length (with its terminating NUL) and the bytes, a sequence a uint32 count and the elements.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from functools import partial
from typing import Any, NamedTuple

import numpy as np
from mcap_ros2._dynamic import generate_dynamic

#: the encapsulation header of little-endian plain CDR
CDR_LE = b"\x00\x01"
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_VECTOR3 = struct.Struct("<3d")
_DOUBLES: dict[int, struct.Struct] = {}
#: string sequences a decoder keeps, by their offset: (their bytes, the strings, the offset after them).
#: Joint names repeat from message to message of a topic; equal bytes are equal strings, read once.
Strings = dict[int, tuple[bytes, tuple[str, ...], int]]
_STRINGS_KEPT = 64

Decoder = Callable[[bytes], Any]


class CdrError(ValueError):
    """Bytes that are not a CDR message of the expected type."""


#: what reading bytes that are no such message raises in these readers
DECODE_ERRORS = (struct.error, IndexError, UnicodeDecodeError, CdrError)


class Time(NamedTuple):
    sec: int
    nanosec: int


class Header(NamedTuple):
    stamp: Time
    frame_id: str


class Clock(NamedTuple):
    clock: Time


class JointState(NamedTuple):
    header: Header
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


class Vector3(NamedTuple):
    x: float
    y: float
    z: float


class Wrench(NamedTuple):
    force: Vector3
    torque: Vector3


class WrenchStamped(NamedTuple):
    header: Header
    wrench: Wrench


class JointTrajectoryPoint(NamedTuple):
    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    accelerations: tuple[float, ...]
    effort: tuple[float, ...]
    time_from_start: Time


class JointTrajectory(NamedTuple):
    header: Header
    joint_names: tuple[str, ...]
    points: tuple[JointTrajectoryPoint, ...]


class UniformTrajectory(NamedTuple):
    """A trajectory_msgs/msg/JointTrajectory whose points all have one value per joint name in each of
    their four arrays, as arrays: one row per point (``time_from_start_ns`` in ns)."""

    header: Header
    joint_names: tuple[str, ...]
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    effort: np.ndarray
    time_from_start_ns: np.ndarray


def _string(data: bytes, at: int) -> tuple[str, int]:
    """The string at ``at`` (aligned to 4 here) and the offset after it."""
    at += -at & 3
    (length,) = _U32.unpack_from(data, at)
    at += 4
    end = at + length
    if end > len(data):
        raise CdrError(f"a string of {length} bytes at byte {at} runs past the end ({len(data)} bytes)")
    return data[at : end - 1].decode(), end


def _strings(data: bytes, at: int, kept: Strings) -> tuple[tuple[str, ...], int]:
    at += -at & 3
    last = kept.get(at)
    if last is not None and data[at : last[2]] == last[0]:
        return last[1], last[2]
    start = at
    (count,) = _U32.unpack_from(data, at)
    at += 4
    if count > len(data) - at:
        raise CdrError(f"a sequence of {count} strings at byte {at} cannot fit in {len(data)} bytes")
    names = []
    for _ in range(count):
        name, at = _string(data, at)
        names.append(name)
    if len(kept) >= _STRINGS_KEPT:
        kept.clear()
    kept[start] = (data[start:at], tuple(names), at)
    return kept[start][1], at


def _float64s(data: bytes, at: int) -> tuple[tuple[float, ...], int]:
    at += -at & 3
    (count,) = _U32.unpack_from(data, at)
    at += 4
    if count == 0:
        return (), at
    at += -(at - 4) & 7
    layout = _DOUBLES.get(count)
    if layout is None:
        if 8 * count > len(data) - at:
            raise CdrError(f"a sequence of {count} float64 at byte {at} cannot fit in {len(data)} bytes")
        layout = _DOUBLES.setdefault(count, struct.Struct(f"<{count}d"))
    return layout.unpack_from(data, at), at + layout.size


def _check_encapsulation(data: bytes) -> None:
    if data[:2] != CDR_LE:
        raise CdrError(f"encapsulation {data[:4].hex()} is not little-endian CDR (000100..)")


def _header(data: bytes) -> tuple[Header, int]:
    _check_encapsulation(data)
    stamp = Time(*_TIME.unpack_from(data, 4))
    frame_id, at = _string(data, 12)
    return Header(stamp, frame_id), at


def clock(data: bytes, kept: Strings) -> Clock:
    """A rosgraph_msgs/msg/Clock."""
    _check_encapsulation(data)
    return Clock(Time(*_TIME.unpack_from(data, 4)))


def clock_ns(data: bytes) -> int:
    """The time a rosgraph_msgs/msg/Clock's bytes carry, in ns; CdrError if they are no Clock."""
    try:
        time = clock(data, {}).clock
    except struct.error as error:
        raise CdrError(f"not a valid CDR rosgraph_msgs/msg/Clock ({len(data)} bytes): {error}") from None
    return time.sec * 1_000_000_000 + time.nanosec


def joint_state(data: bytes, kept: Strings) -> JointState:
    """A sensor_msgs/msg/JointState."""
    header, at = _header(data)
    name, at = _strings(data, at, kept)
    position, at = _float64s(data, at)
    velocity, at = _float64s(data, at)
    effort, _ = _float64s(data, at)
    return JointState(header, name, position, velocity, effort)


def wrench_stamped(data: bytes, kept: Strings) -> WrenchStamped:
    """A geometry_msgs/msg/WrenchStamped."""
    header, at = _header(data)
    at += -(at - 4) & 7
    force = Vector3(*_VECTOR3.unpack_from(data, at))
    torque = Vector3(*_VECTOR3.unpack_from(data, at + _VECTOR3.size))
    return WrenchStamped(header, Wrench(force, torque))


def _point(data: bytes, at: int) -> tuple[JointTrajectoryPoint, int]:
    """The trajectory_msgs/msg/JointTrajectoryPoint at ``at`` and the offset after it."""
    positions, at = _float64s(data, at)
    velocities, at = _float64s(data, at)
    accelerations, at = _float64s(data, at)
    effort, at = _float64s(data, at)
    at += -at & 3
    time_from_start = Time(*_TIME.unpack_from(data, at))
    return JointTrajectoryPoint(positions, velocities, accelerations, effort, time_from_start), at + _TIME.size


def _points_layout(widths: tuple[int, ...], at: int, points: int) -> tuple[struct.Struct, list[int]]:
    """The layout of ``points`` points from ``at`` whose four arrays have ``widths`` elements, and where each
    array's count is among the values it unpacks (the next value starts the array; a time follows every
    fourth array)."""
    parts, counts, position, values = ["<"], [], at, 0
    for _ in range(points):
        for width in widths:
            pad = -position & 3
            parts.append(f"{pad}xI")
            position += pad + 4
            counts.append(values)
            values += 1 + width
            if width:
                pad = -(position - 4) & 7
                parts.append(f"{pad}x{width}d")
                position += pad + 8 * width
        pad = -position & 3
        parts.append(f"{pad}xiI")
        position += pad + _TIME.size
        values += 2
    return struct.Struct("".join(parts)), counts


def joint_trajectory(data: bytes, kept: Strings) -> JointTrajectory:
    """A trajectory_msgs/msg/JointTrajectory.

    Its points usually all have the same widths: after the first point, the points that have its widths
    are unpacked in groups that take a multiple of 8 bytes (so one layout fits them all), one call for
    each group, their counts checked; a point of another shape is read on its own."""
    header, at = _header(data)
    joint_names, at = _strings(data, at, kept)
    at += -at & 3
    (count,) = _U32.unpack_from(data, at)
    at += 4
    if count > len(data) - at:
        raise CdrError(f"a sequence of {count} points at byte {at} cannot fit in {len(data)} bytes")
    points: list[JointTrajectoryPoint] = []
    while len(points) < count:
        start = at
        point, at = _point(data, at)
        points.append(point)
        widths = tuple(len(values) for values in point[:4])
        group = 1 if (at - start) % 8 == 0 else 2
        layout, counts = _points_layout(widths, at, group)
        fitting = min((count - len(points)) // group, (len(data) - at) // layout.size)
        for values in layout.iter_unpack(data[at : at + fitting * layout.size]):
            if any(values[index] != widths[order % 4] for order, index in enumerate(counts)):
                break  # another shape: read on one point at a time
            for first in range(0, len(counts), 4):
                shape = enumerate(counts[first : first + 4])
                arrays = [values[index + 1 : index + 1 + widths[order]] for order, index in shape]
                time_at = counts[first + 3] + 1 + widths[3]
                points.append(JointTrajectoryPoint(*arrays, Time(values[time_at], values[time_at + 1])))
            at += layout.size
    return JointTrajectory(header, joint_names, tuple(points))


def _uniform_points(width: int) -> np.dtype:
    """The layout of a JointTrajectoryPoint with ``width`` values in each array, starting 8-aligned (from the
    end of the encapsulation header): per array a count, 4 bytes of padding and the float64s; then the time."""
    array = 8 + 8 * width
    names = ["positions_count", "positions", "velocities_count", "velocities"]
    names += ["accelerations_count", "accelerations", "effort_count", "effort", "sec", "nanosec"]
    offsets = [0, 8, array, array + 8, 2 * array, 2 * array + 8, 3 * array, 3 * array + 8, 4 * array, 4 * array + 4]
    formats = ["<u4", ("<f8", (width,))] * 4 + ["<i4", "<u4"]
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": 4 * array + 8})


def uniform_trajectory(data: bytes, kept: Strings) -> UniformTrajectory | None:
    """The trajectory_msgs/msg/JointTrajectory as arrays if every point has one value per name in each array
    (what a /reference message has), else None (``joint_trajectory`` reads any other). After the first point
    every point starts 8-aligned, so the others are one numpy record each, their counts checked."""
    header, at = _header(data)
    joint_names, at = _strings(data, at, kept)
    at += -at & 3
    (count,) = _U32.unpack_from(data, at)
    at += 4
    width = len(joint_names)
    if count == 0 or width == 0:
        return None
    first, at = _point(data, at)
    if any(len(values) != width for values in first[:4]):
        return None
    layout = _uniform_points(width)
    rest = count - 1
    if (at - 4) % 8 or len(data) - at < rest * layout.itemsize:
        return None
    records = np.frombuffer(data, layout, count=rest, offset=at)
    columns = []
    for name in ("positions", "velocities", "accelerations", "effort"):
        if np.any(records[name + "_count"] != width):
            return None
        columns.append(np.vstack((getattr(first, name), records[name])))
    times = np.empty(count, dtype=np.int64)
    times[0] = first.time_from_start.sec * 1_000_000_000 + first.time_from_start.nanosec
    times[1:] = records["sec"].astype(np.int64) * 1_000_000_000 + records["nanosec"]
    return UniformTrajectory(header, joint_names, *columns, times)


#: the types read by hand, by their ``pkg/msg/Type`` name: read(data, the decoder's kept strings)
READERS: dict[str, Callable[[bytes, Strings], Any]] = {
    "rosgraph_msgs/msg/Clock": clock,
    "sensor_msgs/msg/JointState": joint_state,
    "geometry_msgs/msg/WrenchStamped": wrench_stamped,
    "trajectory_msgs/msg/JointTrajectory": joint_trajectory,
}


def decoder(type_name: str, schema_encoding: str = "", schema_data: bytes = b"") -> Decoder:
    """What decodes the CDR bytes of ``type_name`` (one for each topic: it keeps the topic's names): a
    hand-written reader, else mcap_ros2's decoder generated from the ``ros2msg`` schema; CdrError if neither
    can, or, when called, if the bytes are not such a message."""
    reader = READERS.get(type_name)
    if reader is None:
        if schema_encoding != "ros2msg" or not schema_data:
            raise CdrError(f"no reader for {type_name} and no ros2msg schema to generate one from")
        try:
            generated = generate_dynamic(type_name, schema_data.decode())[type_name]
        except Exception as error:  # mcap_ros2 raises plain exceptions of several kinds for a bad schema
            raise CdrError(f"the schema of {type_name} does not parse: {error}") from None
        read: Decoder = generated
    else:
        read = partial(reader, kept={})

    def decode(data: bytes) -> Any:
        try:
            return read(data)
        except DECODE_ERRORS as error:
            raise CdrError(f"not a valid CDR {type_name} ({len(data)} bytes): {error}") from None

    return decode
