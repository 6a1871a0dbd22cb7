"""The analytic robot models' per-sample maths, compiled: one implementation, dispatched on a kind.

Each analytic model is an integer kind and a float64 parameter array (its ``kernel_kind`` and
``kernel_parameters``); every function here takes (kind, params, ...) so that other kernels
(the controller's step, the rigid plant) call them from compiled code. Kinds:

- ``SCARA``: the horizontal two-link arm of eq. (40), params = [l1, l2, base_x, base_y],
  beta = [m2 lc2 l1, m2 lc2^2 + I2, m1 lc1^2 + I1 + m2 l1^2 + m2 lc2^2 + I2], g(q) = 0.

URDF arms have no kind (pinocchio is C++): their Python model computes these terms itself.
"""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.compiled import kernel

#: the direct-drive SCARA of eq. (40), horizontal (no gravity)
SCARA = 1
#: the parameter array of a SCARA kind, in this order
SCARA_PARAMETERS = ("l1", "l2", "base_x", "base_y")


@kernel
def _scara_kinematics(params: np.ndarray, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    l1, l2, bx, by = params[0], params[1], params[2], params[3]
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    x = np.empty(2)
    x[0] = bx + (l1 * c1 + l2 * c12)
    x[1] = by + (l1 * s1 + l2 * s12)
    jacobian = np.empty((2, 2))
    jacobian[0, 0] = -l1 * s1 - l2 * s12
    jacobian[0, 1] = -l2 * s12
    jacobian[1, 0] = l1 * c1 + l2 * c12
    jacobian[1, 1] = l2 * c12
    w12 = qd[0] + qd[1]
    jacobian_dot = np.empty((2, 2))
    jacobian_dot[0, 0] = -l1 * c1 * qd[0] - l2 * c12 * w12
    jacobian_dot[0, 1] = -l2 * c12 * w12
    jacobian_dot[1, 0] = -l1 * s1 * qd[0] - l2 * s12 * w12
    jacobian_dot[1, 1] = -l2 * s12 * w12
    return x, jacobian, jacobian_dot


@kernel
def _scara_inertia(q: np.ndarray, beta: np.ndarray) -> np.ndarray:
    coupling = beta[0] * math.cos(q[1])
    inertia = np.empty((2, 2))
    inertia[0, 0] = 2.0 * coupling + beta[2]
    inertia[0, 1] = coupling + beta[1]
    inertia[1, 0] = coupling + beta[1]
    inertia[1, 1] = beta[1]
    return inertia


@kernel
def _scara_bias_forces(q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
    h = beta[0] * math.sin(q[1])
    bias = np.empty(2)
    bias[0] = -h * qd[1] * (2.0 * qd[0] + qd[1])
    bias[1] = h * qd[0] * qd[0]
    return bias


@kernel
def _scara_regressor(q: np.ndarray, qd: np.ndarray, a: np.ndarray, w: np.ndarray) -> np.ndarray:
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    y = np.empty((2, 3))
    y[0, 0] = 2.0 * c2 * a[0] + c2 * a[1] - s2 * (qd[1] * w[0] + (qd[0] + qd[1]) * w[1])
    y[0, 1] = a[1]
    y[0, 2] = a[0]
    y[1, 0] = c2 * a[0] + s2 * qd[0] * w[0]
    y[1, 1] = a[0] + a[1]
    y[1, 2] = 0.0
    return y


@kernel
def _scara_tool_rotation(q: np.ndarray) -> np.ndarray:
    angle = q[0] + q[1]
    c, s = math.cos(angle), math.sin(angle)
    rotation = np.empty((2, 2))
    rotation[0, 0] = c
    rotation[0, 1] = -s
    rotation[1, 0] = s
    rotation[1, 1] = c
    return rotation


@kernel
def model_kinematics(
    kind: int, params: np.ndarray, q: np.ndarray, qd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x(q), J(q) = dx/dq and dJ/dt along qd, shapes (n,), (n, n), (n, n)."""
    if kind == SCARA:
        return _scara_kinematics(params, q, qd)
    raise ValueError("model_kinematics: unknown model kind")


@kernel
def model_tool_rotation(kind: int, params: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Orientation of the tool (wrist-sensor) frame in the task frame, shape (d, d), d the position dimension."""
    if kind == SCARA:
        return _scara_tool_rotation(q)  # the tool's x axis along link 2, at q1 + q2 from the task frame's x
    raise ValueError("model_tool_rotation: unknown model kind")


@kernel
def model_inertia(kind: int, params: np.ndarray, q: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """M(q) of (1) for parameters beta, shape (n, n)."""
    if kind == SCARA:
        return _scara_inertia(q, beta)
    raise ValueError("model_inertia: unknown model kind")


@kernel
def model_bias_forces(kind: int, params: np.ndarray, q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """C(q, qd) qd + g(q) of (1) for parameters beta, shape (n,)."""
    if kind == SCARA:
        return _scara_bias_forces(q, qd, beta)
    raise ValueError("model_bias_forces: unknown model kind")


@kernel
def model_regressor(
    kind: int, params: np.ndarray, q: np.ndarray, qd: np.ndarray, a: np.ndarray, w: np.ndarray, gravity: bool
) -> np.ndarray:
    """Y(q, qd, a, w), shape (n, k), with Y beta = M(q) a + C(q, qd) w (+ g(q) with ``gravity``) (Property 3)."""
    if kind == SCARA:
        return _scara_regressor(q, qd, a, w)  # g(q) = 0 in the horizontal plane
    raise ValueError("model_regressor: unknown model kind")
