"""The task-space terms (4)-(11) and the regressors (15)-(16), compiled: the one implementation.

control.task_space wraps these for Python callers (analysis, tests, the plants' set-up) and the
controller's step kernel (control.step_kernels) calls them from compiled code. Arrays are
float64; n = dimension of x and q, m = constraints.
"""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control import small_linalg
from adaptive_force_control.compiled import kernel
from adaptive_force_control.surfaces.surface_kernels import surface_friction_directions, surface_task_frame


@kernel
def task_terms(
    surface_kind: int,
    surface_params: np.ndarray,
    x: np.ndarray,
    jacobian: np.ndarray,
    jacobian_dot: np.ndarray,
    qd: np.ndarray,
    min_singular_value: float,
) -> tuple:
    """(4)-(6) from the model's x, J, dJ/dt: (xd, r, rd, J_x, J_q, J_q^-1, dJ_q/dt, regular, sigma).

    J_q = J_x J, dJ_q/dt = dJ_x/dt J + J_x dJ/dt, rd = J_q qd; ``regular`` is false (and J_q^-1
    meaningless) when sigma_min(J_q) < min_singular_value, sigma its value or a bound above it.
    """
    xd = small_linalg.matvec(jacobian, qd)
    r, task_jacobian, task_jacobian_dot = surface_task_frame(surface_kind, surface_params, x, xd)
    jq = small_linalg.matmul(task_jacobian, jacobian)
    jq_inv, smallest, regular = small_linalg.conditioned_inverse(jq, min_singular_value)
    jq_dot = small_linalg.matmul(task_jacobian_dot, jacobian) + small_linalg.matmul(task_jacobian, jacobian_dot)
    rd = small_linalg.matvec(jq, qd)
    return xd, r, rd, task_jacobian, jq, jq_inv, jq_dot, regular, smallest


@kernel
def joint_regressor_arguments(
    jq_inv: np.ndarray, jq_dot: np.ndarray, acceleration: np.ndarray, velocity: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(a_q, w_q) with w_q = J_q^-1 w and a_q = J_q^-1 (u - dJ_q/dt w_q): M(r) u + C(r, dr) w + g(r)
    of (9) is J_q^-T [M(q) a_q + C(q, dq) w_q + g(q)]."""
    joint_velocity = small_linalg.matvec(jq_inv, velocity)
    joint_acceleration = small_linalg.matvec(jq_inv, acceleration - small_linalg.matvec(jq_dot, joint_velocity))
    return joint_acceleration, joint_velocity


@kernel
def parameter_regressor_arguments(
    z_r: np.ndarray, z_v: np.ndarray, force_gain: np.ndarray, normal_force: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The task-space (u, w) pairs of the two row blocks of Y_beta (15): ([0; z_vp], [0; z_rp]) gives
    its first m rows and (z_v - [K_f lambda; 0], z_r) the others (see task_space.parameter_regressor)."""
    m = force_gain.shape[0]
    motion_acceleration = z_v.copy()
    motion_acceleration[:m] = 0.0
    motion_velocity = z_r.copy()
    motion_velocity[:m] = 0.0
    acceleration = z_v.copy()
    acceleration[:m] -= force_gain * normal_force
    return motion_acceleration, motion_velocity, acceleration, z_r.copy()


@kernel
def assembled_parameter_regressor(
    jq_inv: np.ndarray, motion_rows: np.ndarray, other_rows: np.ndarray, m: int
) -> np.ndarray:
    """Y_beta of (15): the first m rows of J_q^-T motion_rows, the others of J_q^-T other_rows."""
    first = small_linalg.matmul_transposed(jq_inv, motion_rows)
    rest = small_linalg.matmul_transposed(jq_inv, other_rows)
    rest[:m] = first[:m]
    return rest


@kernel
def friction_regressor(
    surface_kind: int,
    surface_params: np.ndarray,
    x: np.ndarray,
    slip: np.ndarray,
    task_jacobian: np.ndarray,
    task_jacobian_inv: np.ndarray,
    normal_force: np.ndarray,
) -> np.ndarray:
    """Y_mu of (16), shape (n, m): B(mu, r, dr) lambda = J_x^-T W diag(lambda) mu = Y_mu mu."""
    directions = surface_friction_directions(surface_kind, surface_params, x, slip, task_jacobian)
    return small_linalg.matmul_transposed(task_jacobian_inv, directions * normal_force)


@kernel
def slip_direction(motion_velocity: np.ndarray, deadband: float) -> np.ndarray:
    """Unit sliding direction in motion coordinates, sgn(dr_p) of (43) for one coordinate.

    Zero (sgn(0) = 0) when the speed is not above ``deadband``.
    """
    if motion_velocity.shape[0] == 1:
        speed = abs(motion_velocity[0])
    else:
        speed = math.sqrt(np.sum(motion_velocity * motion_velocity))
    if speed <= deadband:
        return np.zeros_like(motion_velocity)
    return motion_velocity / speed
