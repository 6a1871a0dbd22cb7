"""Task-space form of the constrained dynamics, eqs. (4)-(11), and the regressors (15)-(16).

Everything here is a function of the robot model, the surface and the joint state, for
any n joints and m constraints. Matrices that depend on beta are returned per parameter
("basis", shape (k, n, n)) so that the beta-weighted sum gives the matrix for any beta.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adaptive_force_control import small_linalg
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface


class SingularJacobianError(RuntimeError):
    """J_q of (6) is singular (or nearly so) at the current configuration."""


@dataclass(slots=True)
class TaskKinematics:
    """Kinematic quantities of (4)-(6) at one joint state (read, never changed, by its users)."""

    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    r: np.ndarray
    rd: np.ndarray
    jacobian: np.ndarray  # J(q)
    task_jacobian: np.ndarray  # J_x(x)
    joint_task_jacobian: np.ndarray  # J_q = J_x J
    joint_task_jacobian_inv: np.ndarray  # J_q^-1
    task_jacobian_inv: np.ndarray  # J_x^-1 = J J_q^-1
    joint_task_jacobian_dot: np.ndarray  # dJ_q/dt
    constraint_count: int

    @property
    def motion(self) -> np.ndarray:
        """r_p."""
        return self.r[self.constraint_count :]

    @property
    def motion_velocity(self) -> np.ndarray:
        """dr_p/dt."""
        return self.rd[self.constraint_count :]


def task_kinematics(
    model: RobotModel,
    surface: ConstraintSurface,
    q: np.ndarray,
    qd: np.ndarray,
    min_singular_value: float = 1e-6,
) -> TaskKinematics:
    """Evaluate (4)-(6): r, dr/dt = J_q dq/dt, J_q = J_x J and its time derivative."""
    x, jacobian, jacobian_dot = model.kinematics(q, qd)
    xd = jacobian @ qd
    r, task_jacobian, task_jacobian_dot = surface.task_frame(x, xd)
    jq = task_jacobian @ jacobian
    jq_inv, smallest, regular = small_linalg.conditioned_inverse(jq, min_singular_value)
    if not regular:
        raise SingularJacobianError(
            f"J_q is singular at q = {np.round(q, 6).tolist()} "
            f"(smallest singular value {smallest:.3g} < {min_singular_value:.3g})"
        )
    jq_dot = task_jacobian_dot @ jacobian + task_jacobian @ jacobian_dot
    return TaskKinematics(
        q=q,
        qd=qd,
        x=x,
        xd=xd,
        r=r,
        rd=jq @ qd,
        jacobian=jacobian,
        task_jacobian=task_jacobian,
        joint_task_jacobian=jq,
        joint_task_jacobian_inv=jq_inv,
        task_jacobian_inv=jacobian @ jq_inv,
        joint_task_jacobian_dot=jq_dot,
        constraint_count=surface.constraint_count,
    )


def inertia_basis(model: RobotModel, kin: TaskKinematics, joint_inertia_basis: np.ndarray | None = None) -> np.ndarray:
    """M(r) = J_q^-T M(q) J_q^-1 of (9), one matrix per parameter."""
    jinv = kin.joint_task_jacobian_inv
    if joint_inertia_basis is None:
        joint_inertia_basis = model.inertia_basis(kin.q)
    return jinv.T @ joint_inertia_basis @ jinv


def coriolis_basis(model: RobotModel, kin: TaskKinematics, joint_inertia_basis: np.ndarray | None = None) -> np.ndarray:
    """C(r, dr) = J_q^-T (C(q, dq) - M(q) J_q^-1 dJ_q) J_q^-1 of (9), one matrix per parameter.

    ``joint_inertia_basis`` is model.inertia_basis(q), if the caller has it already.
    """
    jinv = kin.joint_task_jacobian_inv
    if joint_inertia_basis is None:
        joint_inertia_basis = model.inertia_basis(kin.q)
    joint_part = model.coriolis_basis(kin.q, kin.qd) - joint_inertia_basis @ (jinv @ kin.joint_task_jacobian_dot)
    return jinv.T @ joint_part @ jinv


def gravity_basis(model: RobotModel, kin: TaskKinematics) -> np.ndarray:
    """g(r) = J_q^-T g(q) of (9), one vector per parameter, shape (k, n)."""
    return model.gravity_basis(kin.q) @ kin.joint_task_jacobian_inv


def friction_matrix(surface: ConstraintSurface, kin: TaskKinematics, mu: np.ndarray, slip: np.ndarray) -> np.ndarray:
    """B(mu, r, dr) = J_x^-T L^T of (9), with L^T = W diag(mu) from (3); shape (n, m)."""
    return kin.task_jacobian_inv.T @ (surface.friction_directions(kin.x, slip, kin.task_jacobian) * mu)


def augmented_inertia(inertia: np.ndarray, force_gain: np.ndarray, force_feedback_gain: np.ndarray) -> np.ndarray:
    """H of (11): M(r) with its upper-left m x m block replaced by (I + G_f) K_f^-1 (K_f > 0)."""
    m = len(force_gain)
    h = inertia.copy()
    h[:m, :m] = np.diag((1.0 + force_feedback_gain) / force_gain)
    return h


def augmented_coriolis(coriolis: np.ndarray, m: int) -> np.ndarray:
    """C_h of (11): C(r, dr) with its upper-left m x m block set to zero."""
    ch = coriolis.copy()
    ch[..., :m, :m] = 0.0
    return ch


def task_inertia(model: RobotModel, kin: TaskKinematics, beta: np.ndarray) -> np.ndarray:
    """M(r) = J_q^-T M(q) J_q^-1 of (9) for parameters beta."""
    jinv = kin.joint_task_jacobian_inv
    return jinv.T @ model.inertia(kin.q, beta) @ jinv


def task_regressor(
    model: RobotModel, kin: TaskKinematics, acceleration: np.ndarray, velocity: np.ndarray, gravity: bool = True
) -> np.ndarray:
    """Regressor of M(r) u + C(r, dr) w (+ g(r)) of (9), shape (n, k), from the joint-space one (Property 3).

    With w_q = J_q^-1 w and a_q = J_q^-1 (u - dJ_q/dt w_q), (9) gives
    M(r) u + C(r, dr) w + g(r) = J_q^-T [M(q) a_q + C(q, dq) w_q + g(q)].
    """
    jinv = kin.joint_task_jacobian_inv
    joint_velocity = jinv @ velocity
    joint_acceleration = jinv @ (acceleration - kin.joint_task_jacobian_dot @ joint_velocity)
    return jinv.T @ model.regressor(kin.q, kin.qd, joint_acceleration, joint_velocity, gravity)


def parameter_regressor(
    model: RobotModel,
    kin: TaskKinematics,
    z_r: np.ndarray,
    z_v: np.ndarray,
    force_gain: np.ndarray,
    normal_force: np.ndarray,
) -> np.ndarray:
    """Y_beta of (15), shape (n, k).

    Y_beta beta = H_beta(r_p) z_v + C_h z_r + g + B'_m lambda, where H_beta is H without its
    known upper-left block (I + G_f) K_f^-1 (that part of H z_v is the known feedforward
    (I + G_f) lambda_d and is kept out of the regressor), and B'_m = -[0; M_21 K_f] of (11).
    H_beta and C_h are M(r) and C(r, dr) with their upper-left m x m blocks removed, so
    Y_beta = Y(z_v, z_r) minus, in the first m rows, Y([z_vf; 0], [z_rf; 0]), and minus, in
    the other rows, the regressor of M(r) [K_f lambda; 0]. Y is linear in its two vector
    arguments (and g does not depend on them), so each row block is one task_regressor:
    the first m rows of Y([0; z_vp], [0; z_rp]) and the others of Y(z_v - [K_f lambda; 0], z_r).
    """
    m = len(force_gain)
    motion_acceleration = z_v.copy()
    motion_acceleration[:m] = 0.0
    motion_velocity = z_r.copy()
    motion_velocity[:m] = 0.0
    acceleration = z_v.copy()
    acceleration[:m] -= force_gain * normal_force
    return np.concatenate(
        [
            task_regressor(model, kin, motion_acceleration, motion_velocity)[:m],
            task_regressor(model, kin, acceleration, z_r)[m:],
        ]
    )


def friction_regressor(
    surface: ConstraintSurface, kin: TaskKinematics, slip: np.ndarray, normal_force: np.ndarray
) -> np.ndarray:
    """Y_mu of (16), shape (n, m): B(mu, r, dr) lambda = Y_mu mu."""
    return kin.task_jacobian_inv.T @ (surface.friction_directions(kin.x, slip, kin.task_jacobian) * normal_force)


def slip_direction(motion_velocity: np.ndarray, deadband: float = 0.0) -> np.ndarray:
    """Unit sliding direction in motion coordinates, sgn(dr_p) of (43) for one coordinate.

    Zero (sgn(0) = 0) when the speed is not above ``deadband``.
    """
    speed = math.hypot(*motion_velocity.tolist())
    if speed <= deadband:
        return np.zeros_like(motion_velocity)
    return motion_velocity / speed
