"""Properties 1-8 of Yao & Tomizuka and the kinematics behind them, against independent derivations.

The SCARA of Section 4 on the semicircle R = 0.2 m. Derivatives are checked by central finite
differences; on-surface states cover r_p in [-0.2, 0.05] m on both elbow branches, where J_q is
well conditioned.
"""

import numpy as np
import pytest

from adaptive_force_control.control import task_space
from adaptive_force_control.control.controller import q_matrix
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.models.scara import ScaraRobot
from adaptive_force_control.plants.plant_interface import state_on_surface
from adaptive_force_control.surfaces.surface import ConstraintSurface
from support.finite_differences import central_difference

STATE_COUNT = 100
ELBOWS = ("up", "down")
GRAVITY = 9.81


def random_joint_states(rng, count=STATE_COUNT):
    """Random q with |q2| in [0.3, pi - 0.3] (away from the singular stretched and folded arm), random qd."""
    q1 = rng.uniform(-np.pi, np.pi, count)
    q2 = rng.choice([-1.0, 1.0], count) * rng.uniform(0.3, np.pi - 0.3, count)
    return np.column_stack([q1, q2]), rng.uniform(-2.0, 2.0, (count, 2))


def surface_states(model, surface, rng, count=STATE_COUNT, motion_range=(-0.2, 0.05)):
    """(q, qd) on the surface with random r_p in motion_range and dr_p/dt in [-0.5, 0.5], elbows alternating."""
    return [
        state_on_surface(model, surface, [rng.uniform(*motion_range)], [rng.uniform(-0.5, 0.5)], ELBOWS[i % 2])
        for i in range(count)
    ]


def physical_parameters(rng, model):
    """Random masses, centre-of-mass distances and inertias of the two links."""
    return {
        "m1": rng.uniform(1.0, 10.0),
        "m2": rng.uniform(0.5, 5.0),
        "lc1": rng.uniform(0.2, 0.8) * model.l1,
        "lc2": rng.uniform(0.2, 0.8) * model.l2,
        "i1": rng.uniform(0.01, 0.3),
        "i2": rng.uniform(0.01, 0.3),
    }


def beta_of(p, l1):
    """beta of Section 4 from the physical parameters."""
    return np.array(
        [
            p["m2"] * p["lc2"] * l1,
            p["m2"] * p["lc2"] ** 2 + p["i2"],
            p["m1"] * p["lc1"] ** 2 + p["i1"] + p["m2"] * l1**2 + p["m2"] * p["lc2"] ** 2 + p["i2"],
        ]
    )


def lagrangian_inertia(q, l1, p):
    """M(q) = sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i from the link Jacobians at the centres of mass."""
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    jv1 = p["lc1"] * np.array([[-s1, 0.0], [c1, 0.0]])
    jv2 = np.array([[-l1 * s1 - p["lc2"] * s12, -p["lc2"] * s12], [l1 * c1 + p["lc2"] * c12, p["lc2"] * c12]])
    jw1 = np.array([[1.0, 0.0]])
    jw2 = np.array([[1.0, 1.0]])
    return p["m1"] * jv1.T @ jv1 + p["i1"] * jw1.T @ jw1 + p["m2"] * jv2.T @ jv2 + p["i2"] * jw2.T @ jw2


def weighted(beta, basis):
    """sum_i beta_i basis_i."""
    return np.tensordot(beta, basis, axes=1)


def task_matrices(model, surface, q, qd, beta):
    """M(r), C(r, rd) and g(r) of (9) for parameters beta, and the kinematics they were built from."""
    kin = task_space.task_kinematics(model, surface, q, qd)
    return (
        weighted(beta, task_space.inertia_basis(model, kin)),
        weighted(beta, task_space.coriolis_basis(model, kin)),
        weighted(beta, task_space.gravity_basis(model, kin)),
        kin,
    )


def task_inertia(model, surface, q, beta):
    """M(r) as a function of q alone."""
    return task_matrices(model, surface, q, np.zeros(model.dof), beta)[0]


def assert_skew(matrix, scale):
    """matrix + matrix^T vanishes relative to scale."""
    np.testing.assert_allclose(matrix + matrix.T, 0.0, rtol=0.0, atol=1e-7 * max(scale, 1.0))


class VerticalScara(ScaraRobot):
    """Test model with gravity: g(q) = beta_1 (G / l1) cos(q1 + q2) [1, 1], the link-2 term of a vertical arm."""

    def gravity_basis(self, q):
        basis = np.zeros((3, 2))
        basis[0] = GRAVITY / self.l1 * np.cos(q[0] + q[1])
        return basis


# --------------------------------------------------------------------- eq. (40) and Properties 1-3
def test_inertia_equals_lagrangian_two_link_arm(scara):
    rng = np.random.default_rng(1)
    qs, _ = random_joint_states(rng)
    for q in qs:
        p = physical_parameters(rng, scara)
        np.testing.assert_allclose(
            scara.inertia(q, beta_of(p, scara.l1)), lagrangian_inertia(q, scara.l1, p), rtol=1e-12, atol=1e-12
        )


def test_coriolis_matrix_is_christoffel_form_of_inertia(scara, true_beta):
    rng = np.random.default_rng(2)
    for q, qd in zip(*random_joint_states(rng), strict=True):
        beta = true_beta if rng.uniform() < 0.5 else beta_of(physical_parameters(rng, scara), scara.l1)
        # dm[k, i, j] = dM_ij / dq_k;  c_ijk = (dM_ij / dq_k + dM_ik / dq_j - dM_jk / dq_i) / 2
        dm = np.array([central_difference(lambda p, b=beta: scara.inertia(p, b), q, e) for e in np.eye(2)])
        christoffel = 0.5 * (np.einsum("kij->ijk", dm) + np.einsum("jik->ijk", dm) - dm)
        coriolis = scara.coriolis(q, qd, beta)
        np.testing.assert_allclose(coriolis, christoffel @ qd, rtol=0.0, atol=1e-7)
        np.testing.assert_allclose(coriolis @ qd, christoffel @ qd @ qd, rtol=0.0, atol=1e-7)


def test_property_2_mdot_minus_2c_is_skew_symmetric(scara, true_beta):
    rng = np.random.default_rng(3)
    for q, qd in zip(*random_joint_states(rng), strict=True):
        m_dot = central_difference(lambda p: scara.inertia(p, true_beta), q, qd)
        assert np.abs(m_dot).max() > 1e-3 * np.abs(qd).max()  # the check below is not vacuous
        assert_skew(m_dot - 2.0 * scara.coriolis(q, qd, true_beta), 1.0)


def test_property_1_joint_inertia_is_spd(scara, true_beta):
    rng = np.random.default_rng(4)
    qs, _ = random_joint_states(rng)
    for q in qs:
        for beta in (true_beta, beta_of(physical_parameters(rng, scara), scara.l1)):
            inertia = scara.inertia(q, beta)
            np.testing.assert_array_equal(inertia, inertia.T)
            assert np.linalg.eigvalsh(inertia).min() > 0.0


def test_gravity_is_zero_for_horizontal_scara(scara, true_beta):
    rng = np.random.default_rng(5)
    for q in random_joint_states(rng, 10)[0]:
        np.testing.assert_array_equal(scara.gravity(q, true_beta), np.zeros(2))


# ------------------------------------------------------------------------------- kinematics
def test_jacobian_matches_forward_kinematics(scara):
    rng = np.random.default_rng(6)
    for q, qd in zip(*random_joint_states(rng), strict=True):
        numeric = np.column_stack([central_difference(scara.forward_kinematics, q, e) for e in np.eye(2)])
        np.testing.assert_allclose(scara.jacobian(q), numeric, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(
            scara.jacobian_dot(q, qd), central_difference(scara.jacobian, q, qd), rtol=0.0, atol=1e-8
        )


def test_surface_task_jacobian_matches_task_coordinates(semicircle):
    rng = np.random.default_rng(7)
    for _ in range(STATE_COUNT):
        rho, theta = rng.uniform(0.1, 0.5), rng.uniform(-2.5, 2.5)  # away from the atan2 cut at theta = pi
        x = rho * np.array([np.sin(theta), np.cos(theta)])
        xd = rng.uniform(-1.0, 1.0, 2)
        numeric = np.column_stack([central_difference(semicircle.task_coordinates, x, e) for e in np.eye(2)])
        np.testing.assert_allclose(semicircle.task_jacobian(x), numeric, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(
            semicircle.task_jacobian_dot(x, xd),
            central_difference(semicircle.task_jacobian, x, xd),
            rtol=1e-7,
            atol=1e-7,
        )


def test_surface_point_is_on_the_surface(semicircle):
    lower, upper = semicircle.motion_limits()
    np.testing.assert_allclose([lower[0], upper[0]], [-0.1 * np.pi, 0.1 * np.pi], rtol=1e-15)
    for r_p in np.linspace(lower[0], upper[0], 41):
        x = semicircle.point(np.array([r_p]))
        np.testing.assert_allclose(np.hypot(*x), 0.2, rtol=1e-15)
        np.testing.assert_allclose(semicircle.task_coordinates(x), [0.0, r_p], rtol=0.0, atol=1e-15)
    # theta = 0 at the top and r_p grows clockwise (eq. 42: theta = atan(x / y))
    np.testing.assert_allclose(semicircle.point(np.array([0.0])), [0.0, 0.2], atol=1e-16)
    assert semicircle.point(np.array([0.05]))[0] > 0.0


@pytest.mark.parametrize("branch", ELBOWS)
def test_inverse_kinematics_round_trip_and_branch(scara, semicircle, branch):
    rng = np.random.default_rng(8)
    on_surface = [semicircle.point(np.array([rng.uniform(-0.2, 0.05)])) for _ in range(STATE_COUNT)]
    reach = rng.uniform(0.13, 0.59, STATE_COUNT)
    heading = rng.uniform(-np.pi, np.pi, STATE_COUNT)
    anywhere = scara.base + reach[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
    for x in [*on_surface, *anywhere]:
        q = scara.inverse_kinematics(x, branch)
        np.testing.assert_allclose(scara.forward_kinematics(q), x, rtol=0.0, atol=1e-13)
        # "up": the elbow lies to the left of the line from the base to x (above it, base on the left), q2 < 0
        elbow = scara.l1 * np.array([np.cos(q[0]), np.sin(q[0])])
        to_x = x - scara.base
        left_of_line = to_x[0] * elbow[1] - to_x[1] * elbow[0] > 0.0
        assert left_of_line == (branch == "up")
        assert (q[1] < 0.0) == (branch == "up")


def test_inverse_kinematics_rejects_unreachable_points(scara, semicircle):
    with pytest.raises(ValueError):
        scara.inverse_kinematics(semicircle.point(np.array([0.1 * np.pi])), "up")  # 0.7 m from the base
    with pytest.raises(ValueError):
        scara.inverse_kinematics(scara.base + np.array([0.05, 0.0]), "down")  # inside l1 - l2 = 0.12 m
    with pytest.raises(ValueError):
        scara.inverse_kinematics(semicircle.point(np.array([0.0])), "sideways")


# -------------------------------------------------------------------------- Properties 4 and 5
def test_property_4_task_inertia_is_spd_and_transformed_joint_inertia(scara, semicircle, true_beta):
    rng = np.random.default_rng(9)
    for q, qd in surface_states(scara, semicircle, rng):
        inertia_r, _, _, kin = task_matrices(scara, semicircle, q, qd, true_beta)
        np.testing.assert_allclose(kin.r, [0.0, kin.r[1]], atol=1e-15)
        jq = semicircle.task_jacobian(scara.forward_kinematics(q)) @ scara.jacobian(q)
        inertia = scara.inertia(q, true_beta)
        expected = np.linalg.solve(jq.T, np.linalg.solve(jq.T, inertia).T)  # J_q^-T M J_q^-1 (M symmetric)
        np.testing.assert_allclose(inertia_r, expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(inertia_r, inertia_r.T, rtol=0.0, atol=1e-12)
        eigenvalues = np.linalg.eigvalsh(inertia_r)
        assert eigenvalues.min() > 0.0
        # (12) pointwise: lambda(M) / sigma_max(J_q)^2 <= lambda(M(r)) <= lambda(M) / sigma_min(J_q)^2
        sigma = np.linalg.svd(jq, compute_uv=False)
        joint_eigenvalues = np.linalg.eigvalsh(inertia)
        assert eigenvalues.min() >= joint_eigenvalues.min() / sigma[0] ** 2 * (1.0 - 1e-12)
        assert eigenvalues.max() <= joint_eigenvalues.max() / sigma[-1] ** 2 * (1.0 + 1e-12)
        # the same kinetic energy in either coordinates
        np.testing.assert_allclose(kin.rd @ inertia_r @ kin.rd, qd @ inertia @ qd, rtol=1e-12, atol=1e-15)


def test_task_jacobian_derivative_and_task_dynamics_match_joint_dynamics(scara, semicircle, true_beta):
    """dJ_q/dt by finite differences, and M(r) rdd + C(r) rd + g(r) = J_q^-T (M qdd + C qd + g) for any qdd."""
    rng = np.random.default_rng(10)
    model = VerticalScara((scara.l1, scara.l2), tuple(scara.base))
    for q, qd in surface_states(model, semicircle, rng):
        inertia_r, coriolis_r, gravity_r, kin = task_matrices(model, semicircle, q, qd, true_beta)

        def joint_task_jacobian(p):
            return semicircle.task_jacobian(model.forward_kinematics(p)) @ model.jacobian(p)

        np.testing.assert_allclose(
            kin.joint_task_jacobian_dot, central_difference(joint_task_jacobian, q, qd), rtol=1e-7, atol=1e-7
        )
        qdd = rng.uniform(-5.0, 5.0, 2)
        rdd = kin.joint_task_jacobian @ qdd + kin.joint_task_jacobian_dot @ qd
        joint_side = (
            model.inertia(q, true_beta) @ qdd + model.coriolis(q, qd, true_beta) @ qd + model.gravity(q, true_beta)
        )
        np.testing.assert_allclose(
            inertia_r @ rdd + coriolis_r @ kin.rd + gravity_r,
            np.linalg.solve(kin.joint_task_jacobian.T, joint_side),
            rtol=1e-10,
            atol=1e-10,
        )


def test_property_5_task_space_mdot_minus_2c_is_skew_symmetric(scara, semicircle, true_beta):
    rng = np.random.default_rng(11)
    for q, qd in surface_states(scara, semicircle, rng):
        _, coriolis_r, _, _ = task_matrices(scara, semicircle, q, qd, true_beta)
        m_dot = central_difference(lambda p: task_inertia(scara, semicircle, p, true_beta), q, qd)
        assert_skew(m_dot - 2.0 * coriolis_r, np.abs(m_dot).max())


# -------------------------------------------------------------------------- Properties 6 and 7
@pytest.mark.parametrize("force_feedback_gain", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("force_gain", [0.02, 0.04])
def test_property_6_augmented_inertia_spd_for_small_force_gain(
    scara, semicircle, true_beta, force_gain, force_feedback_gain
):
    """On the paper's trajectory range r_p in [-R pi / 3, 0]."""
    rng = np.random.default_rng(12)
    k_f, g_f = np.array([force_gain]), np.array([force_feedback_gain])
    for q, _ in surface_states(scara, semicircle, rng, 40, (-0.2 * np.pi / 3.0, 0.0)):
        inertia_r = task_inertia(scara, semicircle, q, true_beta)
        h = task_space.augmented_inertia(inertia_r, k_f, g_f)
        np.testing.assert_allclose(h[0, 0], (1.0 + force_feedback_gain) / force_gain, rtol=1e-15)
        np.testing.assert_array_equal(h[1:, :], inertia_r[1:, :])
        np.testing.assert_array_equal(h[:, 1:], inertia_r[:, 1:])
        assert np.linalg.eigvalsh(h).min() > 0.0


@pytest.mark.parametrize("force_feedback_gain", [0.0, 1.0])
def test_property_6_augmented_inertia_indefinite_beyond_schur_bound(scara, semicircle, true_beta, force_feedback_gain):
    """H > 0 iff (1 + G_f) / K_f exceeds the Schur complement M_12 M_22^-1 M_21 (m = 1)."""
    rng = np.random.default_rng(13)
    g_f = np.array([force_feedback_gain])
    for q, _ in surface_states(scara, semicircle, rng, 40):
        inertia_r = task_inertia(scara, semicircle, q, true_beta)
        schur = inertia_r[0, 1] ** 2 / inertia_r[1, 1]
        critical_gain = (1.0 + force_feedback_gain) / schur
        below = task_space.augmented_inertia(inertia_r, np.array([0.95 * critical_gain]), g_f)
        above = task_space.augmented_inertia(inertia_r, np.array([1.05 * critical_gain]), g_f)
        assert np.linalg.eigvalsh(below).min() > 0.0
        assert np.linalg.eigvalsh(above).min() < 0.0


def test_property_7_hdot_minus_2ch_is_skew_symmetric(scara, semicircle, true_beta):
    rng = np.random.default_rng(14)
    k_f, g_f = np.array([0.02]), np.array([0.5])
    for q, qd in surface_states(scara, semicircle, rng):
        _, coriolis_r, _, kin = task_matrices(scara, semicircle, q, qd, true_beta)
        coriolis_h = task_space.augmented_coriolis(coriolis_r, 1)
        np.testing.assert_array_equal(coriolis_h[0, 0], 0.0)
        np.testing.assert_array_equal(coriolis_h.ravel()[1:], coriolis_r.ravel()[1:])
        per_parameter = task_space.augmented_coriolis(task_space.coriolis_basis(scara, kin), 1)
        np.testing.assert_allclose(weighted(true_beta, per_parameter), coriolis_h, rtol=1e-14, atol=1e-14)

        h_dot = central_difference(
            lambda p: task_space.augmented_inertia(task_inertia(scara, semicircle, p, true_beta), k_f, g_f), q, qd
        )
        assert_skew(h_dot - 2.0 * coriolis_h, np.abs(h_dot).max())


# --------------------------------------------------------------------- Property 8, eqs. (15)-(16)
@pytest.mark.parametrize("model_class", [ScaraRobot, VerticalScara])
def test_parameter_regressor_reproduces_eq_15(scara, semicircle, model_class):
    rng = np.random.default_rng(15)
    model = model_class((scara.l1, scara.l2), tuple(scara.base))
    for q, qd in surface_states(model, semicircle, rng, 50):
        kin = task_space.task_kinematics(model, semicircle, q, qd)
        z_r, z_v = rng.uniform(-1.0, 1.0, 2), rng.uniform(-10.0, 10.0, 2)
        normal_force = rng.uniform(-30.0, 5.0, 1)
        k_f, g_f = rng.uniform(0.005, 0.1, 1), rng.uniform(0.0, 1.0, 1)
        regressor = task_space.parameter_regressor(model, kin, z_r, z_v, k_f, normal_force)
        assert regressor.shape == (2, 3)
        for _ in range(3):  # one regressor serves every beta
            beta_hat = rng.uniform(-1.0, 4.0, 3)
            inertia_r, coriolis_r, gravity_r, _ = task_matrices(model, semicircle, q, qd, beta_hat)
            joint_gravity = model.gravity(q, beta_hat)
            np.testing.assert_allclose(gravity_r, np.linalg.solve(kin.joint_task_jacobian.T, joint_gravity), atol=1e-12)
            h_beta = inertia_r.copy()
            h_beta[0, 0] = 0.0
            coriolis_h = coriolis_r.copy()
            coriolis_h[0, 0] = 0.0
            b_prime_m = -np.array([[0.0], [inertia_r[1, 0] * k_f[0]]])
            expected = h_beta @ z_v + coriolis_h @ z_r + gravity_r + b_prime_m @ normal_force
            scale = np.abs(expected).max() + 1.0
            np.testing.assert_allclose(regressor @ beta_hat, expected, rtol=0.0, atol=1e-12 * scale)
            # the full H z_v of (15): the known block adds the feedforward (1 + G_f) K_f^-1 z_vf
            full = task_space.augmented_inertia(inertia_r, k_f, g_f) @ z_v + coriolis_h @ z_r + gravity_r
            full += b_prime_m @ normal_force
            known = np.array([(1.0 + g_f[0]) / k_f[0] * z_v[0], 0.0])
            np.testing.assert_allclose(regressor @ beta_hat + known, full, rtol=0.0, atol=1e-12 * np.abs(full).max())


def near_surface_states(model, surface, rng, count):
    """(q, qd, on_surface): on-surface states and each with q moved off the surface by up to 0.1 rad."""
    for q, qd in surface_states(model, surface, rng, count):
        yield q, qd, True
        yield q + rng.uniform(-0.1, 0.1, 2), qd, False


@pytest.mark.parametrize("slip", [1.0, -1.0])
def test_friction_directions_are_the_generic_tangent(scara, semicircle, slip):
    """Eq. (43) equals the base class's -J_x^-1 [0; slip] (normalised), on and off the surface."""
    rng = np.random.default_rng(16)
    slip_vector = np.array([slip])
    for q, qd, on_surface in near_surface_states(scara, semicircle, rng, 50):
        x = scara.forward_kinematics(q)
        directions = semicircle.friction_directions(x, slip_vector)
        np.testing.assert_allclose(
            directions, ConstraintSurface.friction_directions(semicircle, x, slip_vector), rtol=0.0, atol=1e-14
        )
        np.testing.assert_allclose(semicircle.task_jacobian(x)[:1] @ directions, 0.0, atol=1e-15)  # D W = 0
        np.testing.assert_allclose(np.linalg.norm(directions), 1.0, rtol=1e-14)
        if on_surface:  # W lambda (lambda < 0) points along the sliding velocity: the force on the environment
            xd = scara.jacobian(q) @ qd
            sliding = np.sign(semicircle.task_jacobian(x)[1] @ xd)
            np.testing.assert_allclose(directions[:, 0] @ xd / np.linalg.norm(xd), -slip * sliding, rtol=1e-12)


@pytest.mark.parametrize("slip", [1.0, -1.0])
def test_friction_matrix_and_regressor(scara, semicircle, slip):
    """B = J_x^-T W diag(mu) of (9) and Y_mu mu = B lambda of (16), on and off the surface."""
    rng = np.random.default_rng(17)
    slip_vector = np.array([slip])
    for q, qd, _ in near_surface_states(scara, semicircle, rng, 50):
        kin = task_space.task_kinematics(scara, semicircle, q, qd)
        directions = semicircle.friction_directions(kin.x, slip_vector)
        mu, normal_force = rng.uniform(0.0, 1.0, 1), rng.uniform(-30.0, 0.0, 1)
        friction = task_space.friction_matrix(semicircle, kin, mu, slip_vector)
        np.testing.assert_allclose(kin.task_jacobian.T @ friction, directions * mu, rtol=0.0, atol=1e-13)
        np.testing.assert_allclose(
            task_space.friction_regressor(semicircle, kin, slip_vector, normal_force) @ mu,
            friction @ normal_force,
            rtol=1e-13,
            atol=1e-13,
        )


def test_friction_vanishes_without_slip(scara, semicircle):
    rng = np.random.default_rng(21)
    for q, _ in surface_states(scara, semicircle, rng, 10):
        x = scara.forward_kinematics(q)
        zero = np.zeros(1)
        for directions in (
            semicircle.friction_directions(x, zero),
            ConstraintSurface.friction_directions(semicircle, x, zero),
        ):
            np.testing.assert_array_equal(directions, np.zeros((2, 1)))


def test_normal_force_recovers_lambda_from_contact_force(scara, semicircle):
    rng = np.random.default_rng(18)
    for index, (q, _) in enumerate(surface_states(scara, semicircle, rng, 50)):
        x = scara.forward_kinematics(q)
        mu = rng.uniform(0.0, 1.0, 1)
        normal_force = rng.uniform(-30.0, 5.0, 1)
        slip = np.array([(-1.0, 0.0, 1.0)[index % 3]])
        force = (semicircle.task_jacobian(x)[:1].T + semicircle.friction_directions(x, slip) * mu) @ normal_force
        np.testing.assert_allclose(semicircle.normal_force(x, force), normal_force, rtol=1e-13, atol=1e-13)


# ------------------------------------------------------------------------------------ Q of (27)
def test_q_matrix_with_exact_estimates(scara, semicircle, true_beta):
    rng = np.random.default_rng(19)
    for q, _ in surface_states(scara, semicircle, rng, 50):
        inertia_r = task_inertia(scara, semicircle, q, true_beta)
        k_f, g_f = rng.uniform(0.0, 0.1, 1), rng.uniform(0.0, 1.0, 1)
        expected = 1.0 + g_f[0] - inertia_r[0, 1] * inertia_r[1, 0] / inertia_r[1, 1] * k_f[0]
        q_exact = q_matrix(inertia_r, inertia_r, np.zeros((2, 1)), k_f, g_f)
        np.testing.assert_allclose(q_exact, [[expected]], rtol=1e-14)
        np.testing.assert_allclose(q_matrix(inertia_r, inertia_r, np.zeros((2, 1)), np.zeros(1), g_f), [[1 + g_f[0]]])


def test_q_matrix_is_schur_complement_of_a(scara, semicircle, true_beta):
    """Q K_f^-1 = A_11 - M_12 M_22^-1 A_21 for A of (26)-(27).

    From (10), (22) and lambda = K_f^-1 ds_f/dt + lambda_d the matrix of ds/dt is
    A = [[(I + G_f - B~_1) K_f^-1, M_12], [M^_21 - B~_2 K_f^-1, M_22]], M^ the estimated M(r).
    """
    rng = np.random.default_rng(20)
    for q, _ in surface_states(scara, semicircle, rng, 50):
        inertia_r = task_inertia(scara, semicircle, q, true_beta)
        inertia_hat = task_inertia(scara, semicircle, q, true_beta * rng.uniform(0.3, 2.0, 3))
        friction_error = rng.uniform(-0.5, 0.5, (2, 1))
        k_f, g_f = rng.uniform(0.005, 0.1, 1), rng.uniform(0.0, 1.0, 1)
        a11 = (1.0 + g_f[0] - friction_error[0, 0]) / k_f[0]
        a21 = inertia_hat[1, 0] - friction_error[1, 0] / k_f[0]
        expected = (a11 - inertia_r[0, 1] / inertia_r[1, 1] * a21) * k_f[0]
        np.testing.assert_allclose(
            q_matrix(inertia_r, inertia_hat, friction_error, k_f, g_f), [[expected]], rtol=1e-12, atol=1e-12
        )


def test_scara_closed_form_regressor_equals_its_bases(scara):
    """ScaraRobot.regressor (closed form) equals the generic M_i a + C_i w + g_i of its bases."""
    rng = np.random.default_rng(40)
    for _ in range(50):
        q, qd, a, w = rng.uniform(-3.0, 3.0, (4, 2))
        generic = RobotModel.regressor(scara, q, qd, a, w)
        np.testing.assert_allclose(scara.regressor(q, qd, a, w), generic, rtol=0.0, atol=1e-13)
        without_gravity = RobotModel.regressor(scara, q, qd, a, w, gravity=False)
        np.testing.assert_allclose(scara.regressor(q, qd, a, w, gravity=False), without_gravity, rtol=0.0, atol=1e-13)
