"""Validation of every input before it reaches the controller or the plant (ROS-free).

Each check returns the usable numbers or raises ``RejectedInputError(kind, reason)``: the
kind is the counter a node reports on /diagnostics, the reason the sentence it logs.
A rejected message is never acted on; it costs at most its own sample.

The checks read plain fields (names, arrays, stamps), so they serve messages as rclpy
delivers them and as a bag reader decodes them alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from adaptive_force_control.compiled import kernel
from adaptive_force_control.trajectories.reference_trajectory import NS, SampledTrajectory

#: the kinds a rejection is counted under
KINDS = ("malformed", "names", "size", "non_finite", "out_of_range", "frame", "stamp_ahead", "stamp_behind", "jump")


class RejectedInputError(ValueError):
    """A message that must not be used: ``kind`` (one of KINDS) and a sentence saying why."""

    def __init__(self, kind: str, reason: str):
        super().__init__(reason)
        self.kind = kind
        self.reason = reason


@dataclass(frozen=True)
class InputLimits:
    """What a plausible input looks like (0 switches a stamp check off)."""

    max_joint_position: float  # |q| (rad)
    max_joint_speed: float  # |dq/dt| (rad/s); also bounds the change of q between two states
    max_force: float  # |F| a wrench may report (N): the sensor's range
    max_stamp_lead: float  # a stamp this far (s) ahead of the node's clock is refused
    max_stamp_age: float  # a stamp this far (s) behind the node's clock is refused


def joint_state_values(
    names: Sequence[str], positions: Sequence[float], velocities: Sequence[float], joints: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """q and dq/dt in the order of ``joints``, matched by name (never by order)."""
    in_order = len(names) > 0 and tuple(names) == tuple(joints) and len(set(joints)) == len(joints)
    if in_order and len(positions) == len(names) and len(velocities) == len(names):  # a driver's usual message
        return np.array(positions, dtype=float), np.array(velocities, dtype=float)
    if len(names) == 0:
        raise RejectedInputError("names", "joint state has no joint names")
    if len(set(names)) != len(names):
        twice = sorted({name for name in names if list(names).count(name) > 1})
        raise RejectedInputError("names", f"joint state names {twice} more than once")
    if len(positions) != len(names) or len(velocities) != len(names):
        raise RejectedInputError(
            "size",
            f"joint state has {len(names)} names, {len(positions)} positions and {len(velocities)} velocities "
            "(needs a position and a velocity for every name)",
        )
    index = {name: i for i, name in enumerate(names)}
    missing = [name for name in joints if name not in index]
    if missing:
        raise RejectedInputError("names", f"joint state lacks joints {missing} (it has {list(names)})")
    order = [index[name] for name in joints]
    return np.array([positions[i] for i in order], dtype=float), np.array([velocities[i] for i in order], dtype=float)


def check_joint_values(q: np.ndarray, qd: np.ndarray, limits: InputLimits) -> None:
    """Finite, and within the joint position and speed a robot can have."""
    fault = joint_values_fault(q, qd, float(limits.max_joint_position), float(limits.max_joint_speed))
    if fault == NOT_FINITE:
        raise RejectedInputError("non_finite", f"joint state is not finite (q = {q.tolist()}, dq/dt = {qd.tolist()})")
    if fault == POSITION_BEYOND:
        raise RejectedInputError(
            "out_of_range", f"|q| = {np.max(np.abs(q)):.6g} rad is beyond {limits.max_joint_position:g} rad"
        )
    if fault == SPEED_BEYOND:
        raise RejectedInputError(
            "out_of_range", f"|dq/dt| = {np.max(np.abs(qd)):.6g} rad/s is beyond {limits.max_joint_speed:g} rad/s"
        )


def check_continuity(
    q: np.ndarray, stamp_ns: int, previous_q: np.ndarray, previous_ns: int, limits: InputLimits, min_interval: float
) -> None:
    """q may differ from the last accepted state's at most by max_joint_speed times the time between
    their stamps (at least ``min_interval``, the sample time), either way: a joint cannot jump."""
    elapsed = max(abs(stamp_ns - previous_ns) / NS, min_interval)
    allowed = limits.max_joint_speed * elapsed
    moved = largest_difference(q, previous_q)
    if moved > allowed:
        raise RejectedInputError(
            "jump",
            f"q moved {moved:.6g} rad in {elapsed:.6g} s since the last accepted state "
            f"(at most {allowed:.6g} rad at {limits.max_joint_speed:g} rad/s)",
        )


def wrench_force(
    frame_id: str, force: Sequence[float], torque: Sequence[float], frames: Sequence[str], limits: InputLimits
) -> np.ndarray:
    """The force (x, y, z) of a wrench in one of ``frames``, finite and within the sensor's range."""
    if frame_id not in frames:
        raise RejectedInputError("frame", f"wrench frame '{frame_id}' is none of {list(frames)}")
    if len(force) != 3 or len(torque) != 3:
        raise RejectedInputError(
            "size", f"wrench has {len(force)} force and {len(torque)} torque components (needs 3 and 3)"
        )
    values = np.array([*force, *torque], dtype=float)
    magnitude = force_magnitude(values, float(limits.max_force))
    if math.isnan(magnitude):
        raise RejectedInputError("non_finite", f"wrench is not finite ({values.tolist()})")
    if magnitude > limits.max_force:
        raise RejectedInputError(
            "out_of_range", f"|F| = {magnitude:.6g} N is beyond the sensor's {limits.max_force:g} N"
        )
    return values[:3]


#: what joint_values_fault finds
JOINT_VALUES_OK, NOT_FINITE, POSITION_BEYOND, SPEED_BEYOND = 0, 1, 2, 3


@kernel
def joint_values_fault(q: np.ndarray, qd: np.ndarray, max_position: float, max_speed: float) -> int:
    """NOT_FINITE, POSITION_BEYOND (some |q| > max_position), SPEED_BEYOND (some |dq/dt| > max_speed), in
    that order of precedence, or JOINT_VALUES_OK."""
    for i in range(q.shape[0]):
        if not math.isfinite(q[i]):
            return NOT_FINITE
    for i in range(qd.shape[0]):
        if not math.isfinite(qd[i]):
            return NOT_FINITE
    for i in range(q.shape[0]):
        if abs(q[i]) > max_position:
            return POSITION_BEYOND
    for i in range(qd.shape[0]):
        if abs(qd[i]) > max_speed:
            return SPEED_BEYOND
    return JOINT_VALUES_OK


@kernel
def largest_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| over the entries (NaN if one is NaN)."""
    largest = 0.0
    for i in range(a.shape[0]):
        difference = abs(a[i] - b[i])
        if math.isnan(difference):
            return difference
        largest = max(largest, difference)
    return largest


@kernel
def force_magnitude(wrench: np.ndarray, max_force: float) -> float:
    """|F| of a wrench [F; moment]: NaN if any of its six entries is not finite; the largest |F_i| when that
    is already beyond ``max_force`` (a norm of 1e300 would overflow), else the norm of F."""
    for i in range(wrench.shape[0]):
        if not math.isfinite(wrench[i]):
            return np.nan
    largest = max(abs(wrench[0]), abs(wrench[1]), abs(wrench[2]))
    if largest > max_force:
        return largest
    return math.sqrt(wrench[0] * wrench[0] + wrench[1] * wrench[1] + wrench[2] * wrench[2])


def warm_up() -> None:
    """Load (or compile) the checks' kernels now, before a loop needs them: each once on valid values."""
    zeros = np.zeros(2)
    joint_values_fault(zeros, zeros, 1.0, 1.0)
    largest_difference(zeros, zeros)
    force_magnitude(np.zeros(6), 1.0)


def check_stamp(stamp_ns: int, now_ns: int, limits: InputLimits, what: str) -> None:
    """A stamp near ``now_ns``, the latest time the node knows (see ``latest_known_ns``): not far ahead of
    it (a stamp from the future would block every later sample) and not far behind it."""
    offset = (stamp_ns - now_ns) / NS
    if limits.max_stamp_lead > 0.0 and offset > limits.max_stamp_lead:
        raise RejectedInputError(
            "stamp_ahead",
            f"{what} stamped {offset:.6g} s ahead of the latest time known (at most {limits.max_stamp_lead:g} s)",
        )
    if limits.max_stamp_age > 0.0 and -offset > limits.max_stamp_age:
        raise RejectedInputError(
            "stamp_behind",
            f"{what} stamped {-offset:.6g} s behind the latest time known (at most {limits.max_stamp_age:g} s)",
        )


def latest_known_ns(clock_ns: int, *accepted_ns: int | None) -> int:
    """The node's clock, or the newest stamp it has accepted if that is later: under /clock the
    node's clock is only as fresh as the last clock message it has handled, and after a stall the
    inputs queued behind it carry later stamps that are no less true."""
    latest = clock_ns
    for stamp in accepted_ns:
        if stamp is not None and stamp > latest:
            latest = stamp
    return latest


def check_reference(
    trajectory: SampledTrajectory, motion_limits: tuple[np.ndarray, np.ndarray], max_contact_force: float
) -> None:
    """r_pd on the surface and lambda_d pressing (negative) within the contact-force limit."""
    lower, upper = motion_limits
    if (trajectory.motion < lower).any() or (trajectory.motion > upper).any():
        raise RejectedInputError(
            "out_of_range",
            f"r_pd reaches {trajectory.motion.min():.6g} .. {trajectory.motion.max():.6g}, off the surface's "
            f"range [{lower.tolist()}, {upper.tolist()}]",
        )
    force = trajectory.normal_force
    if (force > 0.0).any() or (force < -max_contact_force).any():
        raise RejectedInputError(
            "out_of_range",
            f"lambda_d reaches {force.min():.6g} .. {force.max():.6g} N; it must press (<= 0) within the "
            f"contact-force limit {max_contact_force:g} N",
        )


def check_command(torque: Sequence[float], joint_count: int, effort_limits: np.ndarray) -> np.ndarray:
    """A torque command of the right size, finite and within the joints' effort limits."""
    values = np.array(torque, dtype=float)
    if values.shape != (joint_count,):
        raise RejectedInputError("size", f"command has {values.size} torques, expected {joint_count}")
    if not np.isfinite(values).all():
        raise RejectedInputError("non_finite", f"command is not finite ({values.tolist()})")
    if (np.abs(values) > effort_limits).any():
        raise RejectedInputError(
            "out_of_range", f"command {values.tolist()} N m is beyond the effort limits {effort_limits.tolist()} N m"
        )
    return values
