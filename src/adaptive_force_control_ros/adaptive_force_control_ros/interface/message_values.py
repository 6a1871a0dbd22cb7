"""Messages -> the core's values, without any ROS import: stamps, joint states and wrenches as the
control loop's inputs, and /reference -> SampledTrajectory.

They read message fields by name, so they take a message as rclpy delivers it and as an
MCAP reader decodes it from a bag alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from adaptive_force_control.control.loop_inputs import JointStateInput, WrenchInput
from adaptive_force_control.trajectories.reference_trajectory import NS, SampledTrajectory, TrajectoryError
from adaptive_force_control_ros.bags.cdr_messages import DECODE_ERRORS, Strings, joint_trajectory, uniform_trajectory

#: what each point carries, per task coordinate (r_p: r_pd and derivatives; r_f: lambda_d in effort)
POINT_FIELDS = ("positions", "velocities", "accelerations", "effort")


def stamp_ns(stamp: Any) -> int:
    """A builtin_interfaces Time or Duration in nanoseconds."""
    return stamp.sec * NS + stamp.nanosec


def joint_state_input(msg: Any) -> JointStateInput:
    """A sensor_msgs/JointState as the loop's input (its arrays as they are: the loop validates them)."""
    return JointStateInput(stamp_ns(msg.header.stamp), msg.name, msg.position, msg.velocity)


def wrench_input(msg: Any) -> WrenchInput:
    """A geometry_msgs/WrenchStamped as the loop's input."""
    w = msg.wrench
    return WrenchInput(
        stamp_ns(msg.header.stamp),
        msg.header.frame_id,
        (w.force.x, w.force.y, w.force.z),
        (w.torque.x, w.torque.y, w.torque.z),
    )


def task_columns(
    joint_names: Sequence[str], constraint_names: Sequence[str], motion_names: Sequence[str]
) -> tuple[list[int], list[int]]:
    """Where a trajectory's names put the r_f and the r_p entries; TrajectoryError if one is missing."""
    index = {name: i for i, name in enumerate(joint_names)}
    missing = [name for name in [*constraint_names, *motion_names] if name not in index]
    if missing:
        raise TrajectoryError(f"lacks the task coordinates {missing} (it has {list(joint_names)})")
    return [index[name] for name in constraint_names], [index[name] for name in motion_names]


def reference_from_message(msg: Any, constraint_names: Sequence[str], motion_names: Sequence[str]) -> SampledTrajectory:
    """The task trajectory of the message, matched by task-coordinate name; TrajectoryError if unusable."""
    constraint, motion = task_columns(msg.joint_names, constraint_names, motion_names)
    if not msg.points:
        raise TrajectoryError("has no point")
    width = len(msg.joint_names)
    for i, point in enumerate(msg.points):
        for name in POINT_FIELDS:
            if len(getattr(point, name)) != width:
                raise TrajectoryError(
                    f"point {i} has {len(getattr(point, name))} {name}, expected {width} (one per name: "
                    "r_p entries need positions, velocities and accelerations, r_f entries lambda_d in effort)"
                )
    start_ns = stamp_ns(msg.header.stamp)
    times = tuple(start_ns + stamp_ns(p.time_from_start) for p in msg.points)
    columns = {name: np.array([getattr(p, name) for p in msg.points], dtype=float) for name in POINT_FIELDS}
    return SampledTrajectory(
        start_ns,
        times,
        columns["positions"][:, motion],
        columns["velocities"][:, motion],
        columns["accelerations"][:, motion],
        columns["effort"][:, constraint],
    )


def reference_from_cdr(
    data: bytes, constraint_names: Sequence[str], motion_names: Sequence[str], kept: Strings
) -> SampledTrajectory:
    """The task trajectory of a JointTrajectory's CDR bytes (``kept``: the topic's decoder memory): its
    points read as arrays when they all have one value per name (cdr_messages.uniform_trajectory, about
    50 times faster than rclpy's deserialisation for a 1 kHz horizon), any other message read point by
    point and converted by ``reference_from_message``, so both give the same trajectory and errors.
    TrajectoryError if the bytes are no JointTrajectory or the message is unusable."""
    try:
        uniform = uniform_trajectory(data, kept)
        if uniform is None:
            return reference_from_message(joint_trajectory(data, kept), constraint_names, motion_names)
    except DECODE_ERRORS as error:
        raise TrajectoryError(f"is no valid CDR trajectory_msgs/JointTrajectory ({len(data)} bytes): {error}") from None
    constraint, motion = task_columns(uniform.joint_names, constraint_names, motion_names)
    start_ns = stamp_ns(uniform.header.stamp)
    return SampledTrajectory(
        start_ns,
        tuple((start_ns + uniform.time_from_start_ns).tolist()),
        uniform.positions[:, motion],
        uniform.velocities[:, motion],
        uniform.accelerations[:, motion],
        uniform.effort[:, constraint],
    )
