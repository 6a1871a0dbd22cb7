"""The algebra around a URDF arm's pinocchio terms, compiled: the one implementation.

pinocchio gives the tool frame's placement (p, R_tool) and its LOCAL_WORLD_ALIGNED Jacobian and
Jacobian time variation; ``tool_terms`` turns them into the task coordinates x of eq. (1)'s
kinematics (urdf_robot.UrdfRobot: "planar" x = (x, y), "pose" x = [p; theta]), J = dx/dq and
dJ/dt. ``regressor_arguments`` and ``combined_regressor`` are the algebra of
urdf_dynamics.JointSpaceDynamics.physical_regressor around pinocchio's two regressor calls.
Called from Python (the models) and from compiled code (plants.stage_terms, the controller).
"""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.compiled import kernel
from adaptive_force_control.small_linalg import matmul, matvec

#: the Jacobian rows pinocchio gives per frame (linear, then angular velocity)
FRAME_ROWS = 6


@kernel
def _orientation_rates(reference_transposed: np.ndarray, rotation: np.ndarray) -> tuple:
    """theta, E(theta)^-1 R_ref^T and d(E)/dt's factors (cos/sin of pitch and yaw) of R_ref^T R_tool.

    With R = R_z(yaw) R_y(pitch) R_x(roll), omega = E d(theta)/dt for E = [R_z R_y e_x, R_z e_y, e_z]
    (pinocchio's matrixToRpy and computeRpyJacobianInverse, WORLD, in closed form).
    """
    relative = matmul(reference_transposed, rotation)
    r00, r10, r20, r21, r22 = relative[0, 0], relative[1, 0], relative[2, 0], relative[2, 1], relative[2, 2]
    yaw = math.atan2(r10, r00)
    pitch = math.atan2(-r20, math.hypot(r00, r10))
    roll = math.atan2(r21, r22)
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    inverse = np.array([[cy / cp, sy / cp, 0.0], [-sy, cy, 0.0], [cy * sp / cp, sy * sp / cp, 1.0]])
    theta = np.array([roll, pitch, yaw])
    return theta, matmul(inverse, reference_transposed), (cy, sy, cp, sp)


@kernel
def _rpy_jacobian_dot(factors: tuple, theta_dot: np.ndarray) -> np.ndarray:
    """dE/dt of E(theta) (WORLD): pinocchio's computeRpyJacobianTimeDerivative, the same operations."""
    cy, sy, cp, sp = factors
    dp, dy = theta_dot[1], theta_dot[2]
    return np.array(
        [
            [-sp * cy * dp - cp * sy * dy, -cy * dy, 0.0],
            [-sp * sy * dp + cp * cy * dy, -sy * dy, 0.0],
            [-cp * dp, 0.0, 0.0],
        ]
    )


@kernel
def tool_terms(
    pose: bool,
    reference_transposed: np.ndarray,
    translation: np.ndarray,
    rotation: np.ndarray,
    frame_jacobian: np.ndarray,
    frame_jacobian_dot: np.ndarray,
    qd: np.ndarray,
    rates: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, J and dJ/dt (zeros unless ``rates``) from the tool frame's placement and Jacobians.

    "planar" (``pose`` false): x = p[:2], J and dJ/dt the first two rows. "pose": x = [p; theta],
    J = [J_v; E^-1 R_ref^T J_w], dJ/dt = [dJ_v/dt; E^-1 R_ref^T dJ_w/dt - E^-1 dE/dt J_theta],
    J_theta = E^-1 R_ref^T J_w, theta the roll-pitch-yaw angles of R_ref^T R_tool.
    """
    n = qd.shape[0]
    if not pose:
        x = translation[:2].copy()
        jacobian = frame_jacobian[:2].copy()
        jacobian_dot = frame_jacobian_dot[:2].copy() if rates else np.zeros((2, n))
        return x, jacobian, jacobian_dot
    theta, rates_of_omega, factors = _orientation_rates(reference_transposed, rotation)
    x = np.empty(6)
    x[:3] = translation
    x[3:] = theta
    jacobian = np.empty((FRAME_ROWS, n))
    jacobian[:3] = frame_jacobian[:3]
    angle_jacobian = matmul(rates_of_omega, frame_jacobian[3:])
    jacobian[3:] = angle_jacobian
    jacobian_dot = np.zeros((FRAME_ROWS, n))
    if rates:
        rpy_jacobian_dot = _rpy_jacobian_dot(factors, matvec(angle_jacobian, qd))
        inverse_rpy_jacobian = matmul(rates_of_omega, reference_transposed.T)
        jacobian_dot[:3] = frame_jacobian_dot[:3]
        jacobian_dot[3:] = matmul(rates_of_omega, frame_jacobian_dot[3:]) - matmul(
            inverse_rpy_jacobian, matmul(rpy_jacobian_dot, angle_jacobian)
        )
    return x, jacobian, jacobian_dot


@kernel
def regressor_arguments(
    qd: np.ndarray, acceleration: np.ndarray, velocity: np.ndarray
) -> tuple[bool, float, np.ndarray, np.ndarray, np.ndarray]:
    """(polarized, 4 s, qd + s w, 4 s a, qd - s w) of physical_regressor, s = |qd| / |w|.

    ``polarized`` is false when qd or w is zero: then one regressor Y(q, 0, a) is the answer.
    """
    speed_squared = 0.0
    size_squared = 0.0
    for i in range(qd.shape[0]):
        speed_squared += qd[i] * qd[i]
        size_squared += velocity[i] * velocity[i]
    if not (speed_squared > 0.0 and size_squared > 0.0):
        return False, 1.0, np.zeros_like(qd), acceleration.copy(), np.zeros_like(qd)
    s = math.sqrt(speed_squared / size_squared)
    scaled, four_s = s * velocity, 4.0 * s
    return True, four_s, qd + scaled, four_s * acceleration, qd - scaled


@kernel
def combined_regressor(plus: np.ndarray, minus: np.ndarray, four_s: float, pi_of_beta: np.ndarray) -> np.ndarray:
    """Y_beta = [(plus - minus) / (4 s)] P, P = ``pi_of_beta`` (an empty P: Y_beta = Y_pi)."""
    physical = (plus - minus) * (1.0 / four_s)
    if pi_of_beta.shape[0] == 0:
        return physical
    return matmul(physical, pi_of_beta)
