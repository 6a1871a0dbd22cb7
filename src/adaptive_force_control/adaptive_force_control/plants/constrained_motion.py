"""The compiled rigid plant's building blocks: eq. (1) with the contact force (3) at a state, RK4,
the projection onto the constraint and the location of a velocity reversal.

    M(q) qdd + C(q, qd) qd + g(q) + J^T (D^T + W diag(mu)) lambda = tau,
    d2/dt2 Phi(x(q)) = J_qf qdd + dJ_qf/dt qd = 0,

solved together for qdd and lambda (``constrained_system``). The model's and surface's terms at a
state come from ``stage_terms``. Everything here is one compiled implementation (see compiled.py).
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.compiled import kernel
from adaptive_force_control.plants.constrained_system import constrained_solve, dot
from adaptive_force_control.plants.stage_terms import (
    DYNAMICS,
    FRICTION,
    GRAVITY,
    KINEMATICS,
    RATES,
    PlantConstants,
    stage_terms,
)
from adaptive_force_control.small_linalg import (
    inverse,
    matmul,
    matmul_transposed,
    matvec,
    matvec_transposed,
    solve_vector,
)
from adaptive_force_control.surfaces.surface_kernels import normal_component

_EVENT_TOLERANCE = 1e-13
_MAX_EVENT_ITERATIONS = 60
_PROJECTION_TOLERANCE = 1e-15
_MAX_PROJECTION_ITERATIONS = 3

#: how locate_reversal measures the sliding speed: along the slip in r_p, or the contact point's velocity
ALONG_SLIP = 0
ALONG_DIRECTION = 1


@kernel
def sliding_solve(
    plant: PlantConstants, q: np.ndarray, qd: np.ndarray, slip: np.ndarray, torque: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qdd, lambda and the contact-force directions D^T + W diag(mu) of (1) and (3) while sliding along ``slip``."""
    m = plant.constraints
    what = KINEMATICS | RATES | DYNAMICS | (FRICTION if plant.has_friction else 0)
    terms = stage_terms(plant, q, qd, slip, what)
    normals = np.ascontiguousarray(terms.task_jacobian[:m])
    constraint_rows_dot = matmul(terms.task_jacobian_dot[:m], terms.jacobian) + matmul(normals, terms.jacobian_dot)
    friction = terms.friction * plant.mu
    force_directions = normals.T + friction
    inertia_inverse = inverse(terms.inertia)
    rows = matmul(normals, terms.jacobian)
    row_acceleration = matvec(-constraint_rows_dot, qd)
    force = torque - terms.bias
    qdd, normal = constrained_solve(
        inertia_inverse, matmul_transposed(terms.jacobian, force_directions), rows, row_acceleration, force
    )
    if plant.has_friction and not plant.unilateral and (normal > 0.0).any():
        # (3) is written for pressing contact (lambda < 0); a bilateral contact that pulls still has
        # friction mu |lambda| against the motion, so flip those columns.
        force_directions = normals.T + friction * np.where(normal > 0.0, -1.0, 1.0)
        qdd, normal = constrained_solve(
            inertia_inverse, matmul_transposed(terms.jacobian, force_directions), rows, row_acceleration, force
        )
    return qdd, normal, force_directions


@kernel
def rk4(
    plant: PlantConstants, q: np.ndarray, qd: np.ndarray, slip: np.ndarray, torque: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One classical RK4 step of length h while sliding along ``slip``; also lambda at the step's start."""
    k1v, normal, _ = sliding_solve(plant, q, qd, slip, torque)
    k2q = qd + 0.5 * h * k1v
    k2v = sliding_solve(plant, q + 0.5 * h * qd, k2q, slip, torque)[0]
    k3q = qd + 0.5 * h * k2v
    k3v = sliding_solve(plant, q + 0.5 * h * k2q, k3q, slip, torque)[0]
    k4q = qd + h * k3v
    k4v = sliding_solve(plant, q + h * k3q, k4q, slip, torque)[0]
    return (
        q + (h / 6.0) * (qd + 2.0 * k2q + 2.0 * k3q + k4q),
        qd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        normal,
    )


@kernel
def geometry(plant: PlantConstants, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """r(q) and J_q = J_x J at a configuration."""
    terms = stage_terms(plant, q, np.zeros_like(q), np.zeros(0), KINEMATICS)
    return terms.r, matmul(terms.task_jacobian, terms.jacobian)


@kernel
def project_position(plant: PlantConstants, q: np.ndarray, drift: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton projection of q onto Phi(x(q)) = 0, and the constraint rows J_qf there.

    Records the drift it removed in drift[0] (the largest so far).
    """
    m = plant.constraints
    r, jq = geometry(plant, q)
    phi, rows = r[:m], np.ascontiguousarray(jq[:m])
    drift[0] = max(drift[0], np.abs(phi).max())
    for _ in range(_MAX_PROJECTION_ITERATIONS):
        if np.abs(phi).max() <= _PROJECTION_TOLERANCE:
            break
        q = q - matvec_transposed(rows, solve_vector(matmul(rows, rows.T), phi))
        r, jq = geometry(plant, q)
        phi, rows = r[:m], np.ascontiguousarray(jq[:m])
    return q, rows


@kernel
def project_velocity(rows: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """qd with its component across the constraint (J_qf qd) removed."""
    return qd - matvec_transposed(rows, solve_vector(matmul(rows, rows.T), matvec(rows, qd)))


@kernel
def static_force(plant: PlantConstants, q: np.ndarray, torque: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cartesian contact force, lambda and tangential force holding the robot at rest."""
    m = plant.constraints
    terms = stage_terms(plant, q, np.zeros_like(q), np.zeros(0), KINEMATICS | GRAVITY)
    force = solve_vector(np.ascontiguousarray(terms.jacobian.T), torque - terms.gravity)
    normals = np.ascontiguousarray(terms.task_jacobian[:m])
    normal = normal_component(normals, force)
    return force, normal, force - matvec_transposed(normals, normal)


@kernel
def motion_velocity(plant: PlantConstants, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """dr_p/dt at a joint state."""
    terms = stage_terms(plant, q, np.zeros_like(q), np.zeros(0), KINEMATICS)
    return matvec(matmul(terms.task_jacobian[plant.constraints :], terms.jacobian), qd)


@kernel
def speed_along(plant: PlantConstants, q: np.ndarray, qd: np.ndarray, mode: int, direction: np.ndarray) -> float:
    """The sliding speed an event is located on: dr_p/dt . slip (ALONG_SLIP) or the contact point's
    velocity . direction (ALONG_DIRECTION)."""
    if mode == ALONG_SLIP:
        return dot(motion_velocity(plant, q, qd), direction)
    terms = stage_terms(plant, q, np.zeros_like(q), np.zeros(0), KINEMATICS)
    return dot(matvec(terms.jacobian, qd)[: plant.held], direction)


@kernel
def locate_reversal(
    plant: PlantConstants,
    q: np.ndarray,
    qd: np.ndarray,
    slip: np.ndarray,
    torque: np.ndarray,
    h: float,
    mode: int,
    direction: np.ndarray,
) -> float:
    """Time inside the substep from (q, qd) at which the sliding speed (``speed_along``) reaches zero (Illinois)."""
    a, b = 0.0, h
    qa, qda, _ = rk4(plant, q, qd, slip, torque, a)
    qb, qdb, _ = rk4(plant, q, qd, slip, torque, b)
    fa, fb = speed_along(plant, qa, qda, mode, direction), speed_along(plant, qb, qdb, mode, direction)
    side = 0
    c = 0.5 * (a + b)
    for _ in range(_MAX_EVENT_ITERATIONS):
        c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not min(a, b) < c < max(a, b):
            c = 0.5 * (a + b)
        qc, qdc, _ = rk4(plant, q, qd, slip, torque, c)
        fc = speed_along(plant, qc, qdc, mode, direction)
        if abs(fc) < _EVENT_TOLERANCE or abs(b - a) < _EVENT_TOLERANCE:
            return c
        if fc * fb < 0.0:
            a, fa = b, fb
            side = 0
        else:
            if side == 1:
                fa *= 0.5
            side = 1
        b, fb = c, fc
    return c
