"""The interface contract: topic names, QoS, stamps, and message <-> core conversions.

Only translation lives here; the math is the core's.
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

from .reference_conversion import stamp_ns
from .topic_names import (  # noqa: F401 - the contract's names, used through this module by the nodes
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    ESTIMATES_TOPIC,
    JOINT_STATES_TOPIC,
    REFERENCE_TOPIC,
    SIGNALS_TOPIC,
    WRENCH_TOPIC,
)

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


def joint_state_message(
    ns: int, names: Sequence[str], position: np.ndarray, velocity: np.ndarray, effort: np.ndarray
) -> JointState:
    msg = JointState()
    msg.header.stamp = to_stamp(ns)
    msg.name = list(names)
    msg.position = position.tolist()
    msg.velocity = velocity.tolist()
    msg.effort = effort.tolist()
    return msg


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


def wrench_message(ns: int, frame_id: str, force: np.ndarray) -> WrenchStamped:
    """A force (x, y, and z when spatial) as a wrench at the sensor origin (no moment)."""
    msg = WrenchStamped()
    msg.header.stamp = to_stamp(ns)
    msg.header.frame_id = frame_id
    components = [float(v) for v in force] + [0.0] * (3 - len(force))
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = components
    return msg


def reference_message(
    constraint_names: Sequence[str], motion_names: Sequence[str], trajectory: SampledTrajectory
) -> JointTrajectory:
    """The trajectory as joint_trajectory_controller reads one: header stamp = start of the motion,
    each point at ``time_from_start`` after it. r_f entries carry lambda_d in effort; r_p entries
    carry r_pd, dr_pd, d2r_pd."""
    m, p = len(constraint_names), len(motion_names)
    msg = JointTrajectory()
    msg.header.stamp = to_stamp(trajectory.start_ns)
    msg.joint_names = [*constraint_names, *motion_names]
    zeros_m, zeros_p = [0.0] * m, [0.0] * p
    points = []
    for i, t_ns in enumerate(trajectory.times_ns):
        point = JointTrajectoryPoint()
        point.positions = zeros_m + trajectory.motion[i].tolist()
        point.velocities = zeros_m + trajectory.motion_velocity[i].tolist()
        point.accelerations = zeros_m + trajectory.motion_acceleration[i].tolist()
        point.effort = trajectory.normal_force[i].tolist() + zeros_p
        offset = t_ns - trajectory.start_ns  # negative before the start: sec < 0, 0 <= nanosec < 1e9
        point.time_from_start = Duration(sec=offset // 1_000_000_000, nanosec=offset % 1_000_000_000)
        points.append(point)
    msg.points = points
    return msg


def named_values_message(ns: int, names: Sequence[str], values: Sequence[float]) -> JointState:
    """A stamped, element-named vector: a JointState with the values in ``position``."""
    msg = JointState()
    msg.header.stamp = to_stamp(ns)
    msg.name = list(names)
    msg.position = [float(v) for v in values]
    return msg


def command_message(torque: np.ndarray) -> Float64MultiArray:
    return Float64MultiArray(data=torque.tolist())
