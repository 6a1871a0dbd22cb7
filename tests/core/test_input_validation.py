"""Input validation (ROS-free): every kind of bad input is refused under its kind with a sentence
naming the problem; good input passes bit-unchanged, joints matched by name.

Limits are powers of two so that the boundaries (exactly at a limit passes, the next float
beyond it is refused) are exact in floating point.
"""

import math

import numpy as np
import pytest

from adaptive_force_control.control.input_validation import (
    KINDS,
    InputLimits,
    RejectedInputError,
    check_command,
    check_continuity,
    check_joint_values,
    check_reference,
    check_stamp,
    joint_state_values,
    latest_known_ns,
    wrench_force,
)
from adaptive_force_control.trajectories.reference_trajectory import NS, SampledTrajectory, TrajectoryError

LIMITS = InputLimits(
    max_joint_position=4.0, max_joint_speed=2.0, max_force=500.0, max_stamp_lead=0.05, max_stamp_age=1.0
)
JOINTS = ("joint1", "joint2")
FRAMES = ("ft_sensor", "task")
BAD_NUMBERS = (math.nan, math.inf, -math.inf)
EFFORT = np.array([100.0, 50.0])


def rejected(kind, call, *args):
    """The RejectedInputError of ``call(*args)``, checked to be of ``kind`` (a known kind)."""
    with pytest.raises(RejectedInputError) as info:
        call(*args)
    error = info.value
    assert error.kind == kind
    assert kind in KINDS
    assert str(error) == error.reason
    return error.reason


def beyond(value):
    """The next float farther from zero than ``value``."""
    return np.nextafter(value, math.copysign(math.inf, value))


# ------------------------------------------------------------------ joint states
def test_joint_state_is_matched_by_name_and_passes_bit_unchanged():
    """Values come out in the order of ``joints`` whatever the message's order; extra joints are
    ignored and every float is returned bit for bit."""
    names = ["joint2", "gripper", "joint1"]
    positions = [0.1 + 0.2, 7.0, -1.0 / 3.0]
    velocities = [math.pi, -2.5, 5e-324]
    q, qd = joint_state_values(names, positions, velocities, JOINTS)
    assert q.tobytes() == np.array([positions[2], positions[0]]).tobytes()
    assert qd.tobytes() == np.array([velocities[2], velocities[0]]).tobytes()


def test_joint_state_without_names_is_refused():
    """An empty name list is a names fault."""
    assert "no joint names" in rejected("names", joint_state_values, [], [], [], JOINTS)


def test_joint_state_with_a_duplicated_name_is_refused():
    """A name given twice is ambiguous: refused, naming it."""
    reason = rejected("names", joint_state_values, ["joint1", "joint2", "joint1"], [0.0] * 3, [0.0] * 3, JOINTS)
    assert "['joint1']" in reason
    assert "more than once" in reason


def test_joint_state_missing_a_joint_is_refused():
    """A joint the controller needs but the message lacks is named."""
    reason = rejected("names", joint_state_values, ["joint1", "elbow"], [0.0, 0.0], [0.0, 0.0], JOINTS)
    assert "lacks joints ['joint2']" in reason


@pytest.mark.parametrize(
    ("positions", "velocities"),
    [([0.0], [0.0, 0.0]), ([0.0, 0.0], [0.0]), ([0.0, 0.0, 0.0], [0.0, 0.0]), ([], [])],
)
def test_joint_state_of_the_wrong_size_is_refused(positions, velocities):
    """Every name needs exactly one position and one velocity; the counts are said."""
    reason = rejected("size", joint_state_values, list(JOINTS), positions, velocities, JOINTS)
    assert f"2 names, {len(positions)} positions and {len(velocities)} velocities" in reason


@pytest.mark.parametrize("field", ["q", "qd"])
@pytest.mark.parametrize("joint", [0, 1])
@pytest.mark.parametrize("bad", BAD_NUMBERS)
def test_non_finite_joint_values_are_refused(field, joint, bad):
    """NaN, +inf or -inf in any position or velocity is a non_finite fault."""
    values = {"q": np.array([0.5, -0.5]), "qd": np.array([0.25, -0.25])}
    values[field][joint] = bad
    assert "not finite" in rejected("non_finite", check_joint_values, values["q"], values["qd"], LIMITS)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_joint_position_limit_is_inclusive(sign):
    """|q| = max_joint_position passes; the next float beyond it, and 1e300, are out of range."""
    check_joint_values(np.array([0.0, sign * 4.0]), np.zeros(2), LIMITS)
    for value in (beyond(sign * 4.0), sign * 1e300):
        reason = rejected("out_of_range", check_joint_values, np.array([0.0, value]), np.zeros(2), LIMITS)
        assert "|q|" in reason
        assert "beyond 4 rad" in reason


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_joint_speed_limit_is_inclusive(sign):
    """|dq/dt| = max_joint_speed passes; the next float beyond it, and 1e300, are out of range."""
    check_joint_values(np.zeros(2), np.array([sign * 2.0, 0.0]), LIMITS)
    for value in (beyond(sign * 2.0), sign * 1e300):
        reason = rejected("out_of_range", check_joint_values, np.zeros(2), np.array([value, 0.0]), LIMITS)
        assert "|dq/dt|" in reason
        assert "beyond 2 rad/s" in reason


# ------------------------------------------------------------------ continuity
INTERVAL_NS = NS // 128  # 2**-7 s: max_joint_speed * interval = 2**-6 rad exactly
ALLOWED = 2.0 / 128


@pytest.mark.parametrize("joint", [0, 1])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_a_jump_beyond_max_speed_times_interval_is_refused(joint, direction):
    """A move of exactly max_joint_speed x interval passes; one float more is a jump."""
    previous = np.array([0.25, -0.5])
    within = previous.copy()
    within[joint] += direction * ALLOWED
    check_continuity(within, 5 * NS + INTERVAL_NS, previous, 5 * NS, LIMITS, 0.001)
    jump = within.copy()
    jump[joint] = np.nextafter(within[joint], direction * math.inf)
    reason = rejected("jump", check_continuity, jump, 5 * NS + INTERVAL_NS, previous, 5 * NS, LIMITS, 0.001)
    assert "in 0.0078125 s" in reason
    assert "at most 0.015625 rad" in reason


@pytest.mark.parametrize("stamp_ns", [5 * NS, 5 * NS - 1, 5 * NS + 1])
def test_continuity_allows_at_least_the_sample_time(stamp_ns):
    """With equal, older or almost equal stamps the allowed move is max_joint_speed x min_interval."""
    previous = np.array([0.25, -0.5])
    within = previous + np.array([0.0, ALLOWED])
    check_continuity(within, stamp_ns, previous, 5 * NS, LIMITS, 1.0 / 128)
    jump = within.copy()
    jump[1] = np.nextafter(within[1], math.inf)
    rejected("jump", check_continuity, jump, stamp_ns, previous, 5 * NS, LIMITS, 1.0 / 128)


# ------------------------------------------------------------------ wrenches
def test_wrench_force_passes_bit_unchanged_in_either_frame():
    """The force of a good wrench is returned bit for bit; the torque is not part of it."""
    force = [0.1 + 0.2, -1.0 / 3.0, 12.5]
    for frame in FRAMES:
        result = wrench_force(frame, force, [3.0, -4.0, 0.5], FRAMES, LIMITS)
        assert result.tobytes() == np.array(force).tobytes()


@pytest.mark.parametrize("frame", ["", "tool0", "Task"])
def test_wrench_in_an_unknown_frame_is_refused(frame):
    """A frame the controller cannot transform from is named and refused."""
    reason = rejected("frame", wrench_force, frame, [0.0] * 3, [0.0] * 3, FRAMES, LIMITS)
    assert f"'{frame}'" in reason
    assert str(list(FRAMES)) in reason


@pytest.mark.parametrize("component", range(6))
@pytest.mark.parametrize("bad", BAD_NUMBERS)
def test_non_finite_wrench_is_refused(component, bad):
    """NaN, +inf or -inf in any of the six force and torque components is refused."""
    values = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]
    values[component] = bad
    reason = rejected("non_finite", wrench_force, "task", values[:3], values[3:], FRAMES, LIMITS)
    assert "not finite" in reason


@pytest.mark.filterwarnings("ignore:overflow encountered in dot:RuntimeWarning")
def test_wrench_force_limit_is_inclusive():
    """|F| = max_force passes (3-4-5 triangle: exactly 500 N); beyond it, and 1e300 (|F| overflows
    to inf), it is refused."""
    np.testing.assert_array_equal(wrench_force("task", [300.0, -400.0, 0.0], [0.0] * 3, FRAMES, LIMITS), [300, -400, 0])
    tighter = InputLimits(4.0, 2.0, np.nextafter(500.0, 0.0), 0.05, 1.0)
    reason = rejected("out_of_range", wrench_force, "task", [300.0, -400.0, 0.0], [0.0] * 3, FRAMES, tighter)
    assert "|F| = 500 N" in reason
    rejected("out_of_range", wrench_force, "task", [0.0, 0.0, -1e300], [0.0] * 3, FRAMES, LIMITS)


@pytest.mark.parametrize(
    ("force", "torque"), [([1.0, 2.0], [0.0] * 3), ([1.0, 2.0], [0.0] * 4), ([1.0] * 3, [0.0] * 2), ([], [])]
)
def test_wrench_of_the_wrong_size_is_refused(force, torque):
    """A force or torque that is not three components is refused (never read shifted)."""
    reason = rejected("size", wrench_force, "task", force, torque, FRAMES, LIMITS)
    assert f"{len(force)} force and {len(torque)} torque components" in reason


# ------------------------------------------------------------------ stamps
NOW_NS = 1_000 * NS


def test_stamp_ahead_of_the_clock_is_refused_beyond_the_lead():
    """A stamp exactly max_stamp_lead ahead passes; one nanosecond more is refused as stamp_ahead."""
    check_stamp(NOW_NS + 50_000_000, NOW_NS, LIMITS, "wrench")
    reason = rejected("stamp_ahead", check_stamp, NOW_NS + 50_000_001, NOW_NS, LIMITS, "wrench")
    assert reason.startswith("wrench stamped 0.05 s ahead")
    assert "at most 0.05 s" in reason


def test_stamp_behind_the_clock_is_refused_beyond_the_age():
    """A stamp exactly max_stamp_age behind passes; one nanosecond more is refused as stamp_behind."""
    check_stamp(NOW_NS - NS, NOW_NS, LIMITS, "joint state")
    reason = rejected("stamp_behind", check_stamp, NOW_NS - NS - 1, NOW_NS, LIMITS, "joint state")
    assert reason.startswith("joint state stamped 1 s behind")
    assert "at most 1 s" in reason


def test_zero_stamp_limits_switch_the_checks_off():
    """max_stamp_lead = 0 and max_stamp_age = 0 accept any stamp."""
    unchecked = InputLimits(4.0, 2.0, 500.0, 0.0, 0.0)
    check_stamp(NOW_NS + 3600 * NS, NOW_NS, unchecked, "wrench")
    check_stamp(0, NOW_NS, unchecked, "wrench")


# ------------------------------------------------------------------ references
MOTION_LIMITS = (np.array([-0.25]), np.array([0.5]))


def reference(motion, force):
    """A two-point reference with the given r_pd and lambda_d values."""
    return SampledTrajectory(
        0,
        (0, NS // 200),
        np.array(motion, dtype=float).reshape(2, 1),
        np.zeros((2, 1)),
        np.zeros((2, 1)),
        np.array(force, dtype=float).reshape(2, 1),
    )


def test_reference_on_the_surface_and_pressing_within_the_limit_passes():
    """r_pd at the ends of the surface's range and lambda_d from 0 to -limit are accepted."""
    check_reference(reference([-0.25, 0.5], [0.0, -100.0]), MOTION_LIMITS, 100.0)


@pytest.mark.parametrize("motion", [[-0.25, 0.5000001], [np.nextafter(-0.25, -1.0), 0.0], [0.0, 1e300]])
def test_reference_off_the_surface_is_refused(motion):
    """r_pd beyond the surface's range is out of range, naming r_pd."""
    reason = rejected("out_of_range", check_reference, reference(motion, [-10.0, -10.0]), MOTION_LIMITS, 100.0)
    assert "r_pd reaches" in reason
    assert "off the surface's range" in reason


@pytest.mark.parametrize("force", [[-10.0, 5e-324], [-10.0, np.nextafter(-100.0, -math.inf)], [-1e300, -10.0]])
def test_reference_force_not_pressing_or_beyond_the_limit_is_refused(force):
    """lambda_d > 0 (pulling) or below -contact_force is out of range, naming lambda_d."""
    reason = rejected("out_of_range", check_reference, reference([0.0, 0.0], force), MOTION_LIMITS, 100.0)
    assert "lambda_d reaches" in reason
    assert "contact-force limit 100 N" in reason


def test_non_finite_reference_never_reaches_the_check():
    """A NaN in a reference is refused when the trajectory is built (the node counts it as malformed)."""
    with pytest.raises(TrajectoryError, match="not finite"):
        reference([0.0, math.nan], [-10.0, -10.0])


# ------------------------------------------------------------------ commands
def test_good_command_passes_bit_unchanged():
    """A command within the effort limits (the limits themselves included) is returned bit for bit."""
    for torque in ([0.1 + 0.2, -1.0 / 3.0], [100.0, -50.0]):
        assert check_command(torque, 2, EFFORT).tobytes() == np.array(torque).tobytes()


@pytest.mark.parametrize("torque", [[], [1.0], [1.0, 2.0, 3.0], [[1.0, 2.0]], 1.0])
def test_command_of_the_wrong_size_is_refused(torque):
    """Anything but one torque per joint is a size fault."""
    assert "expected 2" in rejected("size", check_command, torque, 2, EFFORT)


@pytest.mark.parametrize("joint", [0, 1])
@pytest.mark.parametrize("bad", BAD_NUMBERS)
def test_non_finite_command_is_refused(joint, bad):
    """NaN or +-inf in any torque is refused as non_finite."""
    torque = [1.0, 2.0]
    torque[joint] = bad
    assert "not finite" in rejected("non_finite", check_command, torque, 2, EFFORT)


@pytest.mark.parametrize("torque", [[beyond(100.0), 0.0], [0.0, beyond(-50.0)], [1e300, 0.0]])
def test_command_beyond_the_effort_limits_is_refused(torque):
    """A torque one float beyond its joint's effort limit (or 1e300) is out of range."""
    assert "beyond the effort limits" in rejected("out_of_range", check_command, torque, 2, EFFORT)


def test_latest_known_time_is_the_clock_or_a_later_accepted_stamp():
    """A lagging clock (under /clock, after a stall) is overtaken by the newest accepted stamp, so the
    next true sample is not refused as ahead; nothing accepted yet leaves the clock."""
    assert latest_known_ns(5 * NS, None, None) == 5 * NS
    assert latest_known_ns(5 * NS, 6 * NS, None) == 6 * NS
    assert latest_known_ns(5 * NS, 4 * NS, 7 * NS) == 7 * NS
    assert latest_known_ns(9 * NS, 6 * NS, 7 * NS) == 9 * NS
    lagging, newest = 2 * NS, 2 * NS + 60_000_000  # the clock 60 ms behind the newest accepted state
    following = newest + 5_000_000
    with pytest.raises(RejectedInputError) as refused:
        check_stamp(following, lagging, LIMITS, "joint state")
    assert refused.value.kind == "stamp_ahead"
    check_stamp(following, latest_known_ns(lagging, newest, None), LIMITS, "joint state")
