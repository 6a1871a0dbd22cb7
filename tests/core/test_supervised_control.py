"""The law under its supervisor: the smooth return to the reference after a safe state.

ResumeBlend is checked against its defining identities (it starts where the robot is, at rest,
ends on the trajectory, and its velocity and acceleration are the derivatives of its motion);
a closed loop with an outage injected as a watchdog would (the plant of Section 4, its
surface made bilateral so that the released robot stays on it) shows what the blend buys.
"""

import numpy as np
import pytest

from adaptive_force_control.configuration.controller_builders import build_supervised_controller
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.controller import Measurement
from adaptive_force_control.control.supervised_control import ResumeBlend, smoothstep
from adaptive_force_control.trajectories.trajectory import Reference
from support.paths import BASELINE


def test_smoothstep_goes_from_0_to_1_with_flat_ends_and_its_derivatives():
    """s(0) = 0, s(1) = 1, s' and s'' vanish at both ends; s' and s'' match central differences."""
    assert smoothstep(0.0) == (0.0, 0.0, 0.0)
    assert smoothstep(1.0) == (1.0, 0.0, 0.0)
    h = 1e-5
    for tau in np.linspace(0.05, 0.95, 19):
        s, ds, dds = smoothstep(tau)
        assert ds == pytest.approx((smoothstep(tau + h)[0] - smoothstep(tau - h)[0]) / (2 * h), abs=1e-8)
        assert dds == pytest.approx((smoothstep(tau + h)[1] - smoothstep(tau - h)[1]) / (2 * h), abs=1e-6)
        assert 0.0 < s < 1.0


def test_resume_blend_starts_where_the_robot_is_and_ends_on_the_trajectory():
    """At its start the blended motion is the robot's (r_p0, v_0); after it, the trajectory itself; in
    between its velocity and acceleration are the time derivatives of its motion (central differences),
    and lambda_d is the trajectory's throughout."""
    trajectory = build_trajectory(load_scenario(BASELINE).trajectory)
    blend = ResumeBlend(2.0, 0.8, np.array([-0.05]), np.array([0.04]))
    start = blend.apply(trajectory.at(2.0))
    np.testing.assert_allclose(start.motion, [-0.05], rtol=0, atol=1e-15)
    np.testing.assert_allclose(start.motion_velocity, [0.04], rtol=0, atol=1e-15)
    reference = trajectory.at(2.8)
    end = blend.apply(reference)
    np.testing.assert_allclose(end.motion, reference.motion, rtol=0, atol=1e-15)
    np.testing.assert_allclose(end.motion_velocity, reference.motion_velocity, rtol=0, atol=1e-15)
    assert blend.done(2.8) and not blend.done(2.79)
    h = 1e-6

    def at(t: float) -> Reference:
        return blend.apply(trajectory.at(t))

    for t in np.linspace(2.05, 2.75, 8):
        velocity = (at(t + h).motion - at(t - h).motion) / (2 * h)
        acceleration = (at(t + h).motion_velocity - at(t - h).motion_velocity) / (2 * h)
        np.testing.assert_allclose(at(t).motion_velocity, velocity, rtol=0, atol=1e-6)
        np.testing.assert_allclose(at(t).motion_acceleration, acceleration, rtol=0, atol=1e-4)
        assert at(t).normal_force.tolist() == trajectory.at(t).normal_force.tolist()


def run_with_outage(blend_time: float, outage=(2.0, 3.0), duration=6.0):
    """The baseline loop on a bilateral surface with a stale input reported over ``outage`` (s); the
    torque, lambda, e_f, e_p and controlling flag of every sample."""
    scenario = override_scenario(
        load_scenario(BASELINE),
        {
            "plant": {"unilateral_contact": False},
            "controller": {"safety.resume_blend_time": blend_time},
            "experiment": {"duration": duration},
        },
    )
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    supervised = build_supervised_controller(scenario.controller, model, surface)
    trajectory = build_trajectory(scenario.trajectory)
    rows = []
    for _ in range(round(duration / scenario.sample_time)):
        measured = plant.measure()
        stale = outage[0] <= measured.time < outage[1]
        faults = [("stale_wrench", "no wrench (injected)")] if stale else []
        step = supervised.step(
            Measurement(measured.position, measured.velocity, measured.contact_force),
            trajectory.at(measured.time),
            None,
            faults,
        )
        signals = step.output.signals
        true_reference = trajectory.at(measured.time)
        rows.append(
            (
                measured.time,
                step.command.torque,
                measured.normal_force[0],
                measured.normal_force[0] - true_reference.normal_force[0],
                signals.motion[0] - true_reference.motion[0],
                step.command.controlling,
            )
        )
        plant.step(step.command.torque)
    return rows, supervised.supervisor.counts


def test_after_an_outage_control_comes_back_without_saturating_and_tracks_again():
    """1 s without a valid input: safe (zero) torque, then control resumes 10 samples after the input is
    back and the reference rejoins the trajectory over 1 s: the torque never saturates, the force stays
    within the limits of the run before, and 1 s after the blend the errors are those of a normal run.
    Without the blend the robot, left behind by its reference, is thrown at it."""
    rows, counts = run_with_outage(blend_time=1.0)
    times = np.array([r[0] for r in rows])
    controlling = np.array([r[5] for r in rows])
    assert not controlling[(times >= 2.0) & (times < 3.0)].any()
    resumed_at = times[(times >= 3.0) & controlling][0]
    assert resumed_at == pytest.approx(3.0 + 10 * 0.005, abs=1e-9)
    assert counts.saturated == 0 and counts.entries == {"stale_wrench": 1}
    force = np.array([r[2] for r in rows])
    assert np.max(np.abs(force)) < 25.0
    late = times > resumed_at + 2.0
    assert np.max(np.abs([r[3] for r in np.array(rows, dtype=object)[late]])) < 1.0
    assert np.max(np.abs([r[4] for r in np.array(rows, dtype=object)[late]])) < 1e-3
    jumped, jumped_counts = run_with_outage(blend_time=0.0)
    jumped_force = np.array([r[2] for r in jumped])
    print(
        f"after a 1 s outage: max |lambda| {np.max(np.abs(force)):.1f} N with the blend, "
        f"{np.max(np.abs(jumped_force)):.1f} N without ({jumped_counts.saturated} saturated samples, "
        f"safe-state entries {jumped_counts.entries})"
    )
    assert jumped_counts.saturated > 0 or np.max(np.abs(jumped_force)) > 2 * np.max(np.abs(force))
