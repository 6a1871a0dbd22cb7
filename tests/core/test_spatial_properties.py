"""Properties 4-8 of the paper for URDF arms on spatial surfaces (a UR5 on a plane, a sphere and a
cylinder; the Panda, one joint locked, on a plane), as tests/test_model_properties.py checks them for
the SCARA on its semicircle. The matrices come from pinocchio (crba, its Coriolis matrix, gravity),
the regressors from task_space, so (15) is checked against an independent implementation."""

import numpy as np
import pytest

from adaptive_force_control.configuration.robot_builders import rpy_rotation
from adaptive_force_control.control import task_space
from adaptive_force_control.surfaces.cylinder import Cylinder
from adaptive_force_control.surfaces.plane import Plane
from adaptive_force_control.surfaces.sphere import Sphere
from support import robots
from support.finite_differences import central_difference

UR5_SEED = np.array([0.0, -1.2, 2.1, -2.4, -1.57, -1.5])
PANDA_SEED = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0])


def ur5():
    return robots.ur5(
        parameters=["wrist_3_link"], orientation_reference=rpy_rotation([np.pi, 0.0, 0.0]), ik_seed=UR5_SEED
    )


def panda():
    return robots.panda(fingers=0.0, orientation_reference=rpy_rotation([np.pi, 0.0, 0.0]), ik_seed=PANDA_SEED)


CASES = {
    "ur5-plane": (ur5, lambda: Plane(np.array([0.45, 0.1, 0.1]), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), 3)),
    "ur5-sphere": (ur5, lambda: Sphere(np.array([0.45, 0.1, -0.2]), 0.3, 3)),
    "ur5-cylinder": (
        ur5,
        lambda: Cylinder(np.array([0.45, 0.1, -0.2]), np.array([0, 1.0, 0]), 0.3, 3, np.array([0, 0, 1.0])),
    ),
    "panda-plane": (panda, lambda: Plane(np.array([0.5, 0.0, 0.2]), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), 3)),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    make_model, make_surface = CASES[request.param]
    model, surface = make_model(), make_surface()
    rng = np.random.default_rng(4)
    home = model.inverse_kinematics(surface.point(np.zeros(surface.motion_count)), "seed")
    states = [(home + rng.uniform(-0.15, 0.15, model.dof), rng.uniform(-1.0, 1.0, model.dof)) for _ in range(8)]
    return model, surface, states


def task_matrices(model, surface, q, qd, beta):
    """M(r), C(r, dr), g(r) of (9) from pinocchio's joint-space matrices (no regressor involved)."""
    kin = task_space.task_kinematics(model, surface, q, qd)
    jinv = kin.joint_task_jacobian_inv
    inertia = model.inertia(q, beta)
    coriolis = jinv.T @ (model.coriolis(q, qd, beta) - inertia @ jinv @ kin.joint_task_jacobian_dot) @ jinv
    return kin, jinv.T @ inertia @ jinv, coriolis, jinv.T @ model.gravity(q, beta)


def along(f, q, qd):
    """d/dt f(q) along dq/dt = qd, by central differences."""
    return central_difference(f, q, qd)


def assert_skew(matrix, scale, tolerance=1e-6):
    np.testing.assert_allclose(matrix + matrix.T, 0.0, atol=tolerance * scale)


def test_property_4_task_inertia_is_spd(case):
    model, surface, states = case
    for q, qd in states:
        _, inertia, _, _ = task_matrices(model, surface, q, qd, model.nominal_parameters)
        np.testing.assert_allclose(inertia, inertia.T, atol=1e-12 * np.abs(inertia).max())
        assert np.linalg.eigvalsh(inertia)[0] > 0.0


def test_property_5_task_mdot_minus_2c_is_skew(case):
    model, surface, states = case
    beta = model.nominal_parameters
    for q, qd in states:
        _, _, coriolis, _ = task_matrices(model, surface, q, qd, beta)
        inertia_dot = along(lambda p, qd=qd: task_matrices(model, surface, p, qd, beta)[1], q, qd)
        assert_skew(inertia_dot - 2.0 * coriolis, np.abs(inertia_dot).max())


@pytest.mark.parametrize("force_feedback_gain", [0.0, 1.0])
def test_property_6_h_is_spd_below_the_schur_bound_and_not_above(case, force_feedback_gain):
    model, surface, states = case
    m = surface.constraint_count
    for q, qd in states[:4]:
        _, inertia, _, _ = task_matrices(model, surface, q, qd, model.nominal_parameters)
        coupling = inertia[:m, m:] @ np.linalg.solve(inertia[m:, m:], inertia[m:, :m])
        bound = (1.0 + force_feedback_gain) / np.linalg.eigvalsh(coupling)[-1]
        for factor, positive in ((0.5, True), (2.0, False)):
            h = task_space.augmented_inertia(inertia, np.array([factor * bound]), np.array([force_feedback_gain]))
            assert bool(np.linalg.eigvalsh(h)[0] > 0.0) is positive


def test_property_7_hdot_minus_2ch_is_skew(case):
    model, surface, states = case
    beta, gains = model.nominal_parameters, (np.array([0.02]), np.array([0.0]))
    m = surface.constraint_count
    for q, qd in states:
        _, _, coriolis, _ = task_matrices(model, surface, q, qd, beta)
        h_dot = along(
            lambda p, qd=qd: task_space.augmented_inertia(task_matrices(model, surface, p, qd, beta)[1], *gains), q, qd
        )
        assert_skew(h_dot - 2.0 * task_space.augmented_coriolis(coriolis, m), np.abs(h_dot).max())


def test_property_8_regressor_reproduces_eq_15_for_any_beta(case):
    """Y_beta beta = H_beta z_v + C_h z_r + g + B'_m lambda (15), for beta near and far from the nominal one."""
    model, surface, states = case
    rng = np.random.default_rng(15)
    m = surface.constraint_count
    for q, qd in states:
        kin = task_space.task_kinematics(model, surface, q, qd)
        z_r, z_v = rng.uniform(-1.0, 1.0, model.dof), rng.uniform(-10.0, 10.0, model.dof)
        force_gain, normal_force = rng.uniform(0.005, 0.1, m), rng.uniform(-30.0, 0.0, m)
        regressor = task_space.parameter_regressor(model, kin, z_r, z_v, force_gain, normal_force)
        for scale in (rng.uniform(0.8, 1.2, model.parameter_count), rng.uniform(-1.0, 3.0, model.parameter_count)):
            beta = model.nominal_parameters * scale
            _, inertia, coriolis, gravity = task_matrices(model, surface, q, qd, beta)
            h_beta = inertia.copy()
            h_beta[:m, :m] = 0.0
            b_prime_m = np.zeros((model.dof, m))
            b_prime_m[m:] = -inertia[m:, :m] * force_gain
            expected = (
                h_beta @ z_v + task_space.augmented_coriolis(coriolis, m) @ z_r + gravity + b_prime_m @ normal_force
            )
            np.testing.assert_allclose(regressor @ beta, expected, rtol=0.0, atol=1e-10 * (np.abs(expected).max() + 1))


def test_friction_regressor_is_the_tangential_force_at_the_contact_point(case):
    """Y_mu mu of (16) is J_x^-T of mu |lambda| against the contact point's velocity (no moment)."""
    model, surface, states = case
    for q, qd in states:
        kin = task_space.task_kinematics(model, surface, q, qd)
        slip = task_space.slip_direction(kin.motion_velocity)
        normal_force = np.array([-20.0])
        velocity = kin.xd[:3] - kin.task_jacobian[0, :3] * (kin.task_jacobian[0, :3] @ kin.xd[:3])
        force = np.zeros(model.dof)
        force[:3] = 0.3 * 20.0 * velocity / np.linalg.norm(velocity)
        expected = np.linalg.solve(kin.task_jacobian.T, force)
        actual = task_space.friction_regressor(surface, kin, slip, normal_force) @ np.array([0.3])
        np.testing.assert_allclose(actual, expected, atol=1e-9 * np.abs(expected).max())
