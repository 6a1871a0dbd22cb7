"""The interface contract: topic names, QoS, stamps, and message <-> core conversions.

Only translation lives here; the math is the core's. The ``*Out`` classes hold one message per
publisher and refill it for every sample (rclpy serializes a message inside ``publish()``, so it
may change afterwards): the same content as a new message at a quarter of the cost,
since a generated message's constructor builds every field anew (benchmarks/bench_messages.py).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from adaptive_force_control.trajectories.reference_trajectory import SampledTrajectory
from adaptive_force_control_ros.interface.message_values import stamp_ns

#: every topic of the loop: reliable, deep enough that a lockstep burst is never dropped
LOOP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def sample_period_ns(sample_time: float) -> int:
    return round(sample_time * 1e9)


def to_stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_stamp(stamp: Time) -> int:
    return stamp_ns(stamp)


def clock_message(ns: int) -> Clock:
    return Clock(clock=to_stamp(ns))


def set_stamp(stamp: Time | Duration, ns: int) -> None:
    """A Time (or Duration) set in place to ``ns``, as to_stamp makes it (negative: sec < 0, 0 <= nanosec < 1e9)."""
    stamp.sec, stamp.nanosec = divmod(ns, 1_000_000_000)


class ClockOut:
    """The /clock message of a publisher, refilled per sample."""

    def __init__(self) -> None:
        self.msg = Clock()

    def message(self, ns: int) -> Clock:
        set_stamp(self.msg.clock, ns)
        return self.msg


class JointStateOut:
    """A joint-state publisher's message (fixed joint names), refilled per sample."""

    def __init__(self, names: Sequence[str]) -> None:
        self.msg = JointState(name=list(names))

    def message(self, ns: int, position: np.ndarray, velocity: np.ndarray, effort: np.ndarray) -> JointState:
        msg = self.msg
        set_stamp(msg.header.stamp, ns)
        msg.position = position.tolist()
        msg.velocity = velocity.tolist()
        msg.effort = effort.tolist()
        return msg


class WrenchOut:
    """A wrench publisher's message (fixed frame), refilled per sample: a force, no moment."""

    def __init__(self, frame_id: str) -> None:
        self.msg = WrenchStamped()
        self.msg.header.frame_id = frame_id

    def message(self, ns: int, force: np.ndarray) -> WrenchStamped:
        msg = self.msg
        set_stamp(msg.header.stamp, ns)
        components = [float(v) for v in force] + [0.0] * (3 - len(force))
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = components
        return msg


class NamedValuesOut:
    """A stamped, element-named vector publisher's message (fixed names, values in ``position``)."""

    def __init__(self, names: Sequence[str]) -> None:
        self.msg = JointState(name=list(names))

    def message(self, ns: int, values: Sequence[float]) -> JointState:
        set_stamp(self.msg.header.stamp, ns)
        self.msg.position = [float(v) for v in values]
        return self.msg


class CommandOut:
    """The command publisher's message, refilled per command."""

    def __init__(self) -> None:
        self.msg = Float64MultiArray()

    def message(self, torque: np.ndarray) -> Float64MultiArray:
        self.msg.data = torque.tolist()
        return self.msg


def joint_state_by_name(msg: JointState, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """q and dq/dt in the order of ``names``, matched by joint name (never by order)."""
    index = {name: i for i, name in enumerate(msg.name)}
    missing = [name for name in names if name not in index]
    if missing:
        raise KeyError(f"joint state lacks joints {missing} (it has {list(msg.name)})")
    if len(msg.velocity) != len(msg.name) or len(msg.position) != len(msg.name):
        raise KeyError("joint state needs a position and a velocity for every joint")
    order = [index[name] for name in names]
    return np.array([msg.position[i] for i in order]), np.array([msg.velocity[i] for i in order])


class ReferenceOut:
    """The /reference publisher's message, refilled per horizon, its points too (as many as the horizon has).

    As joint_trajectory_controller reads a trajectory: header stamp = start of the motion, each
    point at ``time_from_start`` after it (negative before the start: sec < 0, 0 <= nanosec < 1e9).
    r_f entries carry lambda_d in effort; r_p entries carry r_pd, dr_pd, d2r_pd.
    """

    def __init__(self, constraint_names: Sequence[str], motion_names: Sequence[str]) -> None:
        self.msg = JointTrajectory(joint_names=[*constraint_names, *motion_names])
        self.zeros_m, self.zeros_p = [0.0] * len(constraint_names), [0.0] * len(motion_names)

    def message(self, trajectory: SampledTrajectory) -> JointTrajectory:
        msg = self.msg
        start = trajectory.start_ns
        set_stamp(msg.header.stamp, start)
        if len(msg.points) != len(trajectory.times_ns):
            msg.points = [JointTrajectoryPoint() for _ in trajectory.times_ns]
        zeros_m, zeros_p = self.zeros_m, self.zeros_p
        rows = zip(
            msg.points,
            trajectory.times_ns,
            trajectory.motion.tolist(),
            trajectory.motion_velocity.tolist(),
            trajectory.motion_acceleration.tolist(),
            trajectory.normal_force.tolist(),
            strict=True,
        )
        for point, t_ns, motion, velocity, acceleration, normal_force in rows:
            point.positions = zeros_m + motion
            point.velocities = zeros_m + velocity
            point.accelerations = zeros_m + acceleration
            point.effort = normal_force + zeros_p
            set_stamp(point.time_from_start, t_ns - start)
        return msg
