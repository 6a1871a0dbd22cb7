"""The adaptive law (22)-(24) against facts derived independently from the paper."""

import dataclasses
import math

import numpy as np
import pytest

from adaptive_force_control.configuration.controller_builders import build_controller
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.controller import Measurement, q_matrix
from adaptive_force_control.control.task_space import (
    augmented_inertia,
    coriolis_basis,
    inertia_basis,
    task_kinematics,
)
from adaptive_force_control.plants.plant_interface import state_on_surface
from adaptive_force_control.trajectories.trajectory import Reference

BASELINE = "config/scenarios/baseline.yaml"
MOTION_AMPLITUDE = 0.2 * math.pi / 6.0


def sliding_start(sample_time: float, duration: float, **controller):
    """Baseline, but starting mid-stroke (sliding, no reversal for 1 s) with lambda(0) = lambda_d(0)."""
    scenario = load_scenario(BASELINE)
    return override_scenario(
        scenario,
        {
            "plant": {
                "sample_time": sample_time,
                "initial_motion": [-MOTION_AMPLITUDE],
                "initial_motion_velocity": [MOTION_AMPLITUDE * 0.5 * math.pi],
                "initial_normal_force": [-15.0],
            },
            "trajectory": {
                "sample_time": sample_time,
                "motion.r_p.phases": [math.pi / 2],
                "force.r_f.phases": [math.pi / 2],
            },
            "controller": {"sample_time": sample_time, **controller},
            "experiment": {"duration": duration},
        },
    )


def trapezoid_integral(values: np.ndarray, step: float) -> float:
    """Trapezoidal rule over equally spaced samples."""
    return step * (float(np.sum(values)) - 0.5 * (values[0] + values[-1]))


def lyapunov_history(scenario, adaptation_sign: float = 1.0):
    """V of (29) with the true parameters, and W = s^T K_s s + e_p^T R e_p of (31), per sample.

    ``adaptation_sign`` -1 flips the sign of (23)-(24) in the controller (V keeps the true gains).
    """
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    controller = build_controller(scenario.controller, model, surface)
    trajectory = build_trajectory(scenario.trajectory)
    beta, mu = np.array(scenario.plant["parameters"]), np.array(scenario.plant["friction"])
    g = controller.gains
    controller.gains = dataclasses.replace(
        g,
        parameter_adaptation_gain=adaptation_sign * g.parameter_adaptation_gain,
        friction_adaptation_gain=adaptation_sign * g.friction_adaptation_gain,
    )
    values, dissipation = [], []
    steps = round(scenario.duration / scenario.sample_time)
    for k in range(steps + 1):
        measured = plant.measure()
        output = controller.step(
            Measurement(measured.position, measured.velocity, measured.contact_force), trajectory.at(measured.time)
        )
        signals = output.signals
        kin = task_kinematics(model, surface, measured.position, measured.velocity)
        inertia = np.tensordot(beta, inertia_basis(model, kin), axes=1)
        h = augmented_inertia(inertia, g.force_gain, g.force_feedback_gain)
        s, e_p = signals.sliding_vector, signals.motion_error
        beta_error = signals.parameter_estimate - beta
        mu_error = signals.friction_estimate - mu
        values.append(
            0.5 * s @ h @ s
            + 0.5 * np.sum(g.position_gain * e_p**2)
            + 0.5 * np.sum(beta_error**2 / g.parameter_adaptation_gain)
            + 0.5 * np.sum(mu_error**2 / g.friction_adaptation_gain)
        )
        dissipation.append(np.sum(g.tracking_gain * s**2) + np.sum(g.position_gain * g.motion_error_gain * e_p**2))
        if k < steps:
            plant.step(output.torque)
    assert plant.reversals == [], "the window must not contain a friction reversal"
    return np.array(values), np.array(dissipation)


def test_lyapunov_function_decreases_as_eq_31_in_the_continuous_limit():
    mismatches = []
    for sample_time in (1e-3, 2e-4):
        values, dissipation = lyapunov_history(sliding_start(sample_time, 0.5))
        change = values[-1] - values[0]
        predicted = -trapezoid_integral(dissipation, sample_time)
        assert change < 0.0
        mismatches.append(abs(change - predicted) / abs(change))
        assert np.max(np.diff(values)) < 2e-4 * abs(change)
    # dV/dt = -s^T K_s s - e_p^T R e_p holds ever better as T -> 0 (first order in T).
    assert mismatches[1] < 0.003
    assert mismatches[0] / mismatches[1] > 3.0


def test_lyapunov_identity_breaks_with_a_wrong_adaptation_sign():
    values, dissipation = lyapunov_history(sliding_start(2e-4, 0.5), adaptation_sign=-1.0)
    change = values[-1] - values[0]
    predicted = -trapezoid_integral(dissipation, 2e-4)
    assert abs(change - predicted) > 0.05 * abs(predicted)


def random_reference(rng) -> Reference:
    return Reference(
        0.0,
        np.array([rng.uniform(-0.2, 0.0)]),
        np.array([rng.uniform(-0.3, 0.3)]),
        np.array([rng.uniform(-1.0, 1.0)]),
        np.array([rng.uniform(-20.0, -5.0)]),
    )


def test_zero_force_gain_is_the_limit_law_38():
    """K_f = 0 with frozen friction mu_hat = 0 gives (38) exactly: no K_f^-1 anywhere."""
    scenario = override_scenario(
        load_scenario(BASELINE), {"controller": {"force_gain": [0.0], "force_feedback_gain": [0.3]}}
    )
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    rng = np.random.default_rng(3)
    for _ in range(20):
        controller = build_controller(scenario.controller, model, surface)
        controller.force_error_integral = np.array([rng.uniform(-1, 1)])
        q, qd = state_on_surface(model, surface, [rng.uniform(-0.2, 0.0)], [rng.uniform(-0.4, 0.4)], "up")
        reference = random_reference(rng)
        kin = task_kinematics(model, surface, q, qd)
        normal = rng.uniform(-20.0, -5.0)
        force = kin.task_jacobian[0] * normal
        out = controller.step(Measurement(q, qd, force), reference)

        beta_hat = np.array(scenario.controller["initial_parameters"])
        inertia = np.tensordot(beta_hat, inertia_basis(model, kin), axes=1)
        coriolis = np.tensordot(beta_hat, coriolis_basis(model, kin), axes=1)
        d, kp, ks, gf = 50.0, 5000.0, np.array([500.0, 500.0]), 0.3
        e_p = kin.motion[0] - reference.motion[0]
        de_p = kin.motion_velocity[0] - reference.motion_velocity[0]
        s = np.array([0.0, de_p + d * e_p])
        expected = (
            np.array([(1 + gf) * reference.normal_force[0], 0.0])
            + inertia[:, 1] * (reference.motion_acceleration[0] - d * de_p)
            + coriolis[:, 1] * (reference.motion_velocity[0] - d * e_p)
            - np.array([gf * normal, 0.0])
            - ks * s
            - np.array([0.0, kp * e_p])
        )
        np.testing.assert_allclose(out.signals.task_torque, expected, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(out.torque, kin.joint_task_jacobian.T @ expected, rtol=1e-10, atol=1e-9)


def test_measured_friction_law_35_equals_known_friction_when_the_sensor_sees_it():
    """Case 2 uses J_x^-T F_t from the sensor; Case 1 uses B(mu) lambda: equal for the true mu."""
    base = load_scenario(BASELINE)
    known = override_scenario(base, {"controller": {"friction_compensation": "known", "known_friction": [0.2]}})
    measured = override_scenario(base, {"controller": {"friction_compensation": "measured"}})
    model, surface = build_model(base.plant), build_surface(base.plant)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, qd = state_on_surface(model, surface, [rng.uniform(-0.2, 0.0)], [rng.uniform(0.05, 0.4)], "up")
        kin = task_kinematics(model, surface, q, qd)
        normal = np.array([rng.uniform(-20.0, -5.0)])
        force = (kin.task_jacobian[:1].T + surface.friction_directions(kin.x, np.array([1.0])) * 0.2) @ normal
        reference = random_reference(rng)
        tau_known = build_controller(known.controller, model, surface).step(Measurement(q, qd, force), reference)
        tau_measured = build_controller(measured.controller, model, surface).step(Measurement(q, qd, force), reference)
        np.testing.assert_allclose(tau_measured.torque, tau_known.torque, rtol=1e-10, atol=1e-10)
        assert tau_known.signals.normal_force == pytest.approx(normal, rel=1e-12)


def run_estimates(scenario, steps=200):
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    controller = build_controller(scenario.controller, model, surface)
    trajectory = build_trajectory(scenario.trajectory)
    for _ in range(steps):
        m = plant.measure()
        out = controller.step(Measurement(m.position, m.velocity, m.contact_force), trajectory.at(m.time))
        plant.step(out.torque)
    return controller


def test_adaptation_switches():
    base = load_scenario(BASELINE)
    frozen = run_estimates(override_scenario(base, {"controller": {"adaptation": False}}))
    np.testing.assert_array_equal(frozen.parameter_estimate, [0.18, 0.18, 1.8])
    np.testing.assert_array_equal(frozen.friction_estimate, [0.0])

    partial = run_estimates(override_scenario(base, {"controller": {"estimated_parameters": [True, False, True]}}))
    assert partial.parameter_estimate[1] == 0.18
    assert partial.parameter_estimate[0] != 0.18 and partial.parameter_estimate[2] != 1.8

    known = run_estimates(override_scenario(base, {"controller": {"friction_compensation": "known"}}))
    np.testing.assert_array_equal(known.friction_estimate, [0.2])

    adaptive = run_estimates(base)
    assert adaptive.friction_estimate[0] > 0.1


def test_sign_at_rest_hold_keeps_the_last_direction():
    base = load_scenario(BASELINE)
    model, surface = build_model(base.plant), build_surface(base.plant)
    q, qd = state_on_surface(model, surface, [-0.1], [0.2], "up")
    q0, qd0 = state_on_surface(model, surface, [-0.1], [0.0], "up")
    kin = task_kinematics(model, surface, q, qd)
    force = kin.task_jacobian[0] * -10.0
    reference = Reference(0.0, np.array([-0.1]), np.array([0.0]), np.array([0.0]), np.array([-10.0]))
    for mode, expected in (("zero", 0.0), ("hold", 1.0)):
        scenario = override_scenario(base, {"controller": {"sign_at_rest": mode}})
        controller = build_controller(scenario.controller, model, surface)
        assert controller.step(Measurement(q, qd, force), reference).signals.slip[0] == 1.0
        assert controller.step(Measurement(q0, qd0, force), reference).signals.slip[0] == expected


def test_q_matrix_with_friction_error_matches_the_schur_complement():
    """Q K_f^-1 is the Schur complement of A (26)-(27) built from H and B_tilde_m."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        a = rng.normal(size=(2, 2))
        inertia = a @ a.T + 2 * np.eye(2)
        b = rng.normal(size=(2, 2))
        estimate = b @ b.T + 2 * np.eye(2)
        friction_error = rng.normal(size=(2, 1)) * 0.1
        kf, gf = np.array([0.03]), np.array([0.4])
        h = augmented_inertia(inertia, kf, gf)
        inertia_error = estimate - inertia
        tilde_bm = friction_error - np.array([[0.0], [inertia_error[1, 0] * kf[0]]])
        a_matrix = h - np.hstack([tilde_bm / kf, np.zeros((2, 1))])
        schur = a_matrix[0, 0] - a_matrix[0, 1] / a_matrix[1, 1] * a_matrix[1, 0]
        q = q_matrix(inertia, estimate, friction_error, kf, gf)
        assert q[0, 0] / kf[0] == pytest.approx(schur, rel=1e-12)
