"""The constraint surfaces' per-sample maths, compiled: one implementation, dispatched on a kind.

Each surface is an integer kind and a float64 parameter array (its ``kernel_kind`` and
``kernel_parameters``). Kinds and their parameters:

- ``SEMICIRCLE`` (eqs. (41)-(43)): [R]; x in R^2.
- ``PLANE``, ``SPHERE``, ``CYLINDER`` (surfaces.spatial): [orientation_count, o (3), E (9, row
  major: the local frame's axes as rows), R (0 for the plane)]; x = [p; theta] in R^(3 + orientation_count),
  d = E (p - o) the local position, r = [phi(d); psi_1(d); psi_2(d); theta].
"""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control import small_linalg
from adaptive_force_control.compiled import kernel

SEMICIRCLE = 1
PLANE = 2
SPHERE = 3
CYLINDER = 4
#: length of a spatial kind's parameter array: orientation_count, o, E, R
SPATIAL_PARAMETER_COUNT = 14


@kernel
def _frame(params: np.ndarray) -> np.ndarray:
    """E of a spatial kind's parameters."""
    frame = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            frame[i, j] = params[4 + 3 * i + j]
    return frame


@kernel
def _semicircle_frame(radius: float, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    px, py, vx, vy = x[0], x[1], xd[0], xd[1]
    r = np.empty(2)
    r[0] = math.hypot(px, py) - radius
    r[1] = radius * math.atan2(px, py)
    rho2 = px * px + py * py
    rho = math.sqrt(rho2)
    k = radius / rho2
    jx = np.empty((2, 2))
    jx[0, 0] = px / rho
    jx[0, 1] = py / rho
    jx[1, 0] = k * py
    jx[1, 1] = -k * px
    rho_dot = (px * vx + py * vy) / rho
    k_dot = -2.0 * radius * (px * vx + py * vy) / (rho2 * rho2)
    jx_dot = np.empty((2, 2))
    jx_dot[0, 0] = vx / rho - px * rho_dot / rho2
    jx_dot[0, 1] = vy / rho - py * rho_dot / rho2
    jx_dot[1, 0] = k_dot * py + k * vy
    jx_dot[1, 1] = -k_dot * px - k * vx
    return r, jx, jx_dot


@kernel
def _local_frame(kind: int, radius: float, d: np.ndarray, dd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """[phi; psi_1; psi_2](d), its Jacobian d/dd and that Jacobian's time derivative along dd."""
    coordinates = np.zeros(3)
    jacobian = np.zeros((3, 3))
    jacobian_dot = np.zeros((3, 3))
    if kind == PLANE:
        for i in range(3):
            coordinates[i] = d[i]
            jacobian[i, i] = 1.0
    elif kind == SPHERE:
        h, a, b = d[0], d[1], d[2]
        hd, ad, bd = dd[0], dd[1], dd[2]
        distance = math.sqrt(h * h + a * a + b * b)
        coordinates[0] = distance - radius
        coordinates[1] = radius * math.atan2(a, h)
        coordinates[2] = radius * math.atan2(b, h)
        sa, sb = h * h + a * a, h * h + b * b
        ka, kb = radius / sa, radius / sb
        jacobian[0, 0], jacobian[0, 1], jacobian[0, 2] = h / distance, a / distance, b / distance
        jacobian[1, 0], jacobian[1, 1] = -ka * a, ka * h
        jacobian[2, 0], jacobian[2, 2] = -kb * b, kb * h
        distance_dot = (h * hd + a * ad + b * bd) / distance
        ka_dot = -2.0 * ka * (h * hd + a * ad) / sa
        kb_dot = -2.0 * kb * (h * hd + b * bd) / sb
        for i in range(3):
            jacobian_dot[0, i] = (dd[i] - d[i] * (distance_dot / distance)) / distance
        jacobian_dot[1, 0], jacobian_dot[1, 1] = -ka_dot * a - ka * ad, ka_dot * h + ka * hd
        jacobian_dot[2, 0], jacobian_dot[2, 2] = -kb_dot * b - kb * bd, kb_dot * h + kb * hd
    elif kind == CYLINDER:
        height, c1, c2 = d[0], d[1], d[2]
        c1d, c2d = dd[1], dd[2]
        coordinates[0] = math.hypot(c1, c2) - radius
        coordinates[1] = radius * math.atan2(c2, c1)
        coordinates[2] = height
        distance2 = c1 * c1 + c2 * c2
        distance = math.sqrt(distance2)
        k = radius / distance2
        jacobian[0, 1], jacobian[0, 2] = c1 / distance, c2 / distance
        jacobian[1, 1], jacobian[1, 2] = -k * c2, k * c1
        jacobian[2, 0] = 1.0
        radial_rate = c1 * c1d + c2 * c2d
        k_dot = -2.0 * k * radial_rate / distance2
        scale_dot = -radial_rate / (distance2 * distance)
        jacobian_dot[0, 1] = c1d / distance + scale_dot * c1
        jacobian_dot[0, 2] = c2d / distance + scale_dot * c2
        jacobian_dot[1, 1] = -k_dot * c2 - k * c2d
        jacobian_dot[1, 2] = k_dot * c1 + k * c1d
    else:
        raise ValueError("surface kernels: unknown spatial surface kind")
    return coordinates, jacobian, jacobian_dot


@kernel
def _spatial_frame(
    kind: int, params: np.ndarray, x: np.ndarray, xd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = x.shape[0]
    frame = _frame(params)
    d = np.zeros(3)
    dd = np.zeros(3)
    for i in range(3):
        for j in range(3):
            d[i] += frame[i, j] * (x[j] - params[1 + j])
            dd[i] += frame[i, j] * xd[j]
    local, local_jacobian, local_jacobian_dot = _local_frame(kind, params[13], d, dd)
    r = x.copy()
    r[:3] = local
    jx = np.eye(n)
    jx[:3, :3] = small_linalg.matmul(local_jacobian, frame)
    jx_dot = np.zeros((n, n))
    jx_dot[:3, :3] = small_linalg.matmul(local_jacobian_dot, frame)
    return r, jx, jx_dot


@kernel
def surface_task_frame(
    kind: int, params: np.ndarray, x: np.ndarray, xd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """r(x) of (4), J_x = dr/dx of (6) and dJ_x/dt along xd, shapes (n,), (n, n), (n, n)."""
    if kind == SEMICIRCLE:
        return _semicircle_frame(params[0], x, xd)
    return _spatial_frame(kind, params, x, xd)


@kernel
def surface_friction_directions(
    kind: int, params: np.ndarray, x: np.ndarray, slip: np.ndarray, task_jacobian: np.ndarray
) -> np.ndarray:
    """W(x, slip), shape (n, m), with the friction force of (3) F_t = W diag(mu) lambda.

    Each column is minus the unit Cartesian sliding direction of the contact point (the
    position part of J_x^-1 [0; slip]); zero when the end effector does not slide or only
    turns. For the semicircle this is eq. (43) in closed form.
    """
    n = x.shape[0]
    if kind == SEMICIRCLE:
        directions = np.empty((2, 1))
        scale = -slip[0] / math.hypot(x[0], x[1])
        directions[0, 0] = x[1] * scale
        directions[1, 0] = -x[0] * scale
        return directions
    directions = np.zeros((n, 1))
    if not np.any(slip != 0.0):
        return directions
    target = np.zeros(n)
    target[1:] = slip
    velocity_direction = small_linalg.solve_vector(task_jacobian, target)
    sliding_speed = math.sqrt(velocity_direction[0] ** 2 + velocity_direction[1] ** 2 + velocity_direction[2] ** 2)
    if sliding_speed == 0.0:
        return directions
    for i in range(3):
        directions[i, 0] = -(velocity_direction[i] / sliding_speed)
    return directions


@kernel
def surface_point(kind: int, params: np.ndarray, motion_coordinates: np.ndarray) -> np.ndarray:
    """The point x on the surface (r_f = 0) with r_p = motion_coordinates."""
    if kind == SEMICIRCLE:
        radius = params[0]
        theta = motion_coordinates[0] / radius
        point = np.empty(2)
        point[0] = radius * math.sin(theta)
        point[1] = radius * math.cos(theta)
        return point
    radius = params[13]
    local = np.zeros(3)
    if kind == PLANE:
        local[1], local[2] = motion_coordinates[0], motion_coordinates[1]
    elif kind == SPHERE:
        u, v = motion_coordinates[0] / radius, motion_coordinates[1] / radius
        direction = np.array([math.cos(u) * math.cos(v), math.sin(u) * math.cos(v), math.cos(u) * math.sin(v)])
        local = radius * direction / math.sqrt(np.sum(direction * direction))
    elif kind == CYLINDER:
        angle = motion_coordinates[0] / radius
        local[0], local[1], local[2] = motion_coordinates[1], radius * math.cos(angle), radius * math.sin(angle)
    else:
        raise ValueError("surface_point: unknown surface kind")
    frame = _frame(params)
    point = np.empty(3 + motion_coordinates.shape[0] - 2)
    for j in range(3):
        point[j] = params[1 + j]
        for i in range(3):
            point[j] += frame[i, j] * local[i]
    point[3:] = motion_coordinates[2:]
    return point


@kernel
def normal_component(normals: np.ndarray, force: np.ndarray) -> np.ndarray:
    """lambda = (D D^T)^-1 D F: the normal part of (3) for constraint normals D (rows, shape (m, n)).

    The friction part of (3) is tangent to the surface (D F_t = 0), so it drops out.
    """
    m, n = normals.shape
    gram = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            total = 0.0
            for p in range(n):
                total += normals[i, p] * normals[j, p]
            gram[i, j] = total
    return small_linalg.solve_vector(gram, small_linalg.matvec(normals, force))
