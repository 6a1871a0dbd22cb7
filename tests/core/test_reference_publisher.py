"""When which horizon of the reference is handed out (trajectories/reference_publisher), without ROS.

Against independent facts: the knots lie on the sample grid from the motion's start and carry
the analytic reference bit for bit; before the start the reference is the motion's initial
point at rest; a new horizon is due exactly when the newest state passes the last one's middle.
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.configuration.trajectory_builders import build_reference_publisher, build_trajectory
from support.paths import BASELINE

T_NS = 5_000_000


def publisher(**changes: object):
    params = {**load_scenario(BASELINE).trajectory, **changes}
    return build_reference_publisher(params), build_trajectory(params)


def test_nothing_is_due_before_the_first_joint_state():
    references, _ = publisher()
    assert not references.due()


def test_the_motion_starts_at_the_first_state_plus_the_delay_and_the_knots_are_the_analytic_reference():
    references, trajectory = publisher(start_delay=0.5)
    assert references.observe(3 * T_NS) and not references.observe(4 * T_NS)
    assert references.start_ns == 3 * T_NS + 500_000_000
    horizon = references.next_horizon()
    assert len(horizon.times_ns) == 201  # 1 s at T
    first = (4 * T_NS - references.start_ns) // T_NS  # the newest state's knot, before the start
    assert list(horizon.times_ns) == [references.start_ns + j * T_NS for j in range(first, first + 201)]
    initial = trajectory.at(0.0)
    for i, j in enumerate(range(first, first + 201)):
        if j < 0:  # held at the initial point, at rest
            np.testing.assert_array_equal(horizon.motion[i], initial.motion)
            np.testing.assert_array_equal(horizon.motion_velocity[i], 0.0)
            np.testing.assert_array_equal(horizon.normal_force[i], initial.normal_force)
        else:
            analytic = trajectory.at(j * 0.005)
            np.testing.assert_array_equal(horizon.motion[i], analytic.motion)
            np.testing.assert_array_equal(horizon.motion_acceleration[i], analytic.motion_acceleration)
            np.testing.assert_array_equal(horizon.normal_force[i], analytic.normal_force)


def test_a_new_horizon_is_due_once_the_newest_state_is_past_the_middle_of_the_last():
    references, _ = publisher(horizon=0.1)
    references.observe(0)
    last = references.next_horizon().last_ns
    assert last == 20 * T_NS  # 21 knots from the first state
    middle = last - 10 * T_NS
    references.observe(middle - T_NS)
    assert not references.due()
    references.observe(middle)
    assert references.due()
    again = references.next_horizon()
    assert again.first_ns == middle and again.last_ns == middle + 20 * T_NS


def test_point_stride_spaces_the_knots_by_whole_samples():
    references, _ = publisher(point_stride=4, horizon=0.2)
    references.observe(0)
    horizon = references.next_horizon()
    assert np.all(np.diff(horizon.times_ns) == 4 * T_NS) and len(horizon.times_ns) == 11
