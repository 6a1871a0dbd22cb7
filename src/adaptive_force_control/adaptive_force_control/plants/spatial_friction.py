"""Two-dimensional Coulomb friction of the rigid plant, compiled.

With more than one motion coordinate (a spatial arm on a plane, sphere or cylinder: one
constraint, the contact point sliding in two dimensions, the tool free to turn) friction
is two-dimensional Coulomb friction, F_t = -mu |lambda| v_t / |v_t|, along the contact
point's own tangential velocity v_t. Its direction is held over each substep (taken at the
substep's start: an O(h) error in the direction where the path curves, which ``substeps``
reduces; re-evaluating it at every RK4 stage makes the velocity chatter around zero
instead of stopping). The stick-slip model:
  - sliding stops when the velocity along the held direction reaches zero, an event
    located inside the substep as in the one-coordinate case, or when the speed falls
    below ``stick_speed``: the tangential velocity is then removed (the remaining joint
    motion, e.g. the tool turning, is kept);
  - while stuck the contact point is held by two more constraint rows (its tangential
    position coordinates do not move) and the static tangential force they need is
    compared with the cone mu |lambda| at every substep;
  - it slides off when that force leaves the cone, in the direction d for which the
    tangential acceleration under sliding friction -mu |lambda| d points along d (found by
    fixed-point iteration from the static force's direction).
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.compiled import kernel
from adaptive_force_control.plants.constrained_motion import (
    ALONG_DIRECTION,
    locate_reversal,
    project_position,
    project_velocity,
    rk4,
    sliding_solve,
)
from adaptive_force_control.plants.constrained_system import constrained_solve, dot
from adaptive_force_control.plants.stage_terms import DYNAMICS, KINEMATICS, RATES, PlantConstants, stage_terms
from adaptive_force_control.small_linalg import inverse, matmul, matvec, matvec_transposed, solve_vector
from adaptive_force_control.surfaces.surface_kernels import normal_component

_ONSET_ITERATIONS = 8
#: lambda above this (N) means the surface would have to pull on the end effector
CONTACT_RELEASE_TOLERANCE = 1e-9
#: what a substep reports (see rigid_sample)
PROCEED = 0
CONTACT_LOST = 1


@kernel
def length(vector: np.ndarray) -> float:
    """|vector| (as numpy.linalg.norm computes it: the square root of the dot product)."""
    return np.sqrt(dot(vector, vector))


@kernel
def contact_lost(plant: PlantConstants, normal: np.ndarray, report: np.ndarray) -> bool:
    """Whether a unilateral contact's lambda would pull (> CONTACT_RELEASE_TOLERANCE); lambda goes to ``report``."""
    if plant.unilateral and (normal > CONTACT_RELEASE_TOLERANCE).any():
        report[: normal.shape[0]] = normal
        return True
    return False


@kernel
def sliding_direction(plant: PlantConstants, task_jacobian: np.ndarray, xd: np.ndarray, slip: np.ndarray) -> np.ndarray:
    """Unit direction of dr_p/dt when the contact point slides, else ``slip`` (the onset direction)."""
    if length(xd[: plant.held]) == 0.0:
        return slip
    motion_velocity = matvec(task_jacobian[plant.constraints :], xd)
    return motion_velocity / length(motion_velocity)


@kernel
def holding_rows(plant: PlantConstants, q: np.ndarray) -> np.ndarray:
    """The rows of J_q that hold the contact point: r_f and its tangential r_p entries."""
    terms = stage_terms(plant, q, np.zeros_like(q), np.zeros(0), KINEMATICS)
    return matmul(terms.task_jacobian[: plant.held], terms.jacobian)


@kernel
def solve_stuck(
    plant: PlantConstants, q: np.ndarray, qd: np.ndarray, torque: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """qdd with the contact point held, the Cartesian contact force F, lambda, and J_x (2-D friction, stuck)."""
    held, m = plant.held, plant.constraints
    terms = stage_terms(plant, q, qd, np.zeros(0), KINEMATICS | RATES | DYNAMICS)
    holding = np.ascontiguousarray(terms.task_jacobian[:held])
    rows = matmul(holding, terms.jacobian)
    rows_dot = matmul(terms.task_jacobian_dot[:held], terms.jacobian) + matmul(holding, terms.jacobian_dot)
    inertia_inverse = inverse(terms.inertia)
    qdd, multipliers = constrained_solve(inertia_inverse, rows.T, rows, matvec(-rows_dot, qd), torque - terms.bias)
    force = matvec_transposed(holding, multipliers)
    normals = np.ascontiguousarray(terms.task_jacobian[:m])
    return qdd, force, normal_component(normals, force), terms.task_jacobian


@kernel
def inside_cone(plant: PlantConstants, task_jacobian: np.ndarray, force: np.ndarray, normal: np.ndarray) -> bool:
    """|F_t| <= mu |lambda| for the contact force F (one constraint)."""
    normals = np.ascontiguousarray(task_jacobian[: plant.constraints])
    tangential = (force - matvec_transposed(normals, normal))[: plant.held]
    return length(tangential) <= np.sum(plant.mu * np.abs(normal))


@kernel
def motion_direction(plant: PlantConstants, task_jacobian: np.ndarray, cartesian_direction: np.ndarray) -> np.ndarray:
    """Unit dr_p for the contact point moving along ``cartesian_direction`` (orientation still)."""
    motion = matvec(task_jacobian[plant.constraints :, : plant.held], cartesian_direction)
    return motion / length(motion)


@kernel
def release_direction(
    plant: PlantConstants, q: np.ndarray, qd: np.ndarray, torque: np.ndarray, force: np.ndarray
) -> np.ndarray:
    """Slip direction at the onset of 2-D sliding from the static force F: d with the tangential
    acceleration along d."""
    m, held = plant.constraints, plant.held
    terms = stage_terms(plant, q, np.zeros_like(q), np.zeros(0), KINEMATICS)
    task_jacobian = terms.task_jacobian
    normals = np.ascontiguousarray(task_jacobian[:m])
    tangential = force - matvec_transposed(normals, normal_component(normals, force))
    direction = tangential[:held] / length(tangential[:held])
    normal_block = np.ascontiguousarray(normals[:, :held])
    for _ in range(_ONSET_ITERATIONS):
        slip = motion_direction(plant, task_jacobian, direction)
        qdd = sliding_solve(plant, q, qd, slip, torque)[0]
        acceleration = matvec(terms.jacobian, qdd)[:held]
        acceleration = acceleration - matvec_transposed(normal_block, matvec(normal_block, acceleration))
        size = length(acceleration)
        if size == 0.0:
            break
        direction = acceleration / size
    return motion_direction(plant, task_jacobian, direction)


@kernel
def slip_at_rest(plant: PlantConstants, q: np.ndarray, qd: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """Zero (stuck) when the static force lies in the cone, else the direction it slides off in."""
    _, force, normal, task_jacobian = solve_stuck(plant, q, qd, torque)
    if inside_cone(plant, task_jacobian, force, normal):
        return np.zeros(q.shape[0] - plant.constraints)
    return release_direction(plant, q, qd, torque, force)


@kernel
def rk4_stuck(
    plant: PlantConstants, q: np.ndarray, qd: np.ndarray, torque: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of length h with the contact point held."""
    k1v = solve_stuck(plant, q, qd, torque)[0]
    k2q = qd + 0.5 * h * k1v
    k2v = solve_stuck(plant, q + 0.5 * h * qd, k2q, torque)[0]
    k3q = qd + 0.5 * h * k2v
    k3v = solve_stuck(plant, q + 0.5 * h * k2q, k3q, torque)[0]
    k4q = qd + h * k3v
    k4v = solve_stuck(plant, q + h * k3q, k4q, torque)[0]
    return (
        q + (h / 6.0) * (qd + 2.0 * k2q + 2.0 * k3q + k4q),
        qd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
    )


@kernel
def hold(
    plant: PlantConstants, q: np.ndarray, qd: np.ndarray, torque: np.ndarray, duration: float, drift: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The state after ``duration`` with the contact point held (stuck)."""
    q, qd = rk4_stuck(plant, q, qd, torque, duration)
    q = project_position(plant, q, drift)[0]
    return q, project_velocity(holding_rows(plant, q), qd)


@kernel
def tangential_direction(plant: PlantConstants, q: np.ndarray, qd: np.ndarray, slip: np.ndarray) -> np.ndarray:
    """The contact point's velocity, or (at rest) the Cartesian direction of ``slip``."""
    held, m = plant.held, plant.constraints
    terms = stage_terms(plant, q, np.zeros_like(q), np.zeros(0), KINEMATICS)
    velocity = matvec(terms.jacobian, qd)[:held]
    if velocity.any():
        return velocity
    return solve_vector(terms.task_jacobian, np.concatenate((np.zeros(m), slip)))[:held]


@kernel
def spatial_substep(
    plant: PlantConstants,
    q: np.ndarray,
    qd: np.ndarray,
    slip: np.ndarray,
    torque: np.ndarray,
    start: float,
    h: float,
    drift: np.ndarray,
    reversals: np.ndarray,
    report: np.ndarray,
) -> int:
    """One substep under 2-D friction (module docstring): updates q, qd, slip in place; times of
    stopping go to ``reversals`` (count in reversals[0]); CONTACT_LOST (lambda in ``report``) or PROCEED."""
    held = plant.held
    if not slip.any():
        _, force, normal, task_jacobian = solve_stuck(plant, q, qd, torque)
        if contact_lost(plant, normal, report):
            return CONTACT_LOST
        if inside_cone(plant, task_jacobian, force, normal):
            q[:], qd[:] = hold(plant, q, qd, torque, h, drift)
            return PROCEED
        slip[:] = release_direction(plant, q, qd, torque, force)
    direction = tangential_direction(plant, q, qd, slip)
    q1, qd1, normal = rk4(plant, q, qd, slip, torque, h)
    if contact_lost(plant, normal, report):
        return CONTACT_LOST
    terms = stage_terms(plant, q1, np.zeros_like(q1), np.zeros(0), KINEMATICS)
    if dot(matvec(terms.jacobian, qd1)[:held], direction) < 0.0:
        crossing = locate_reversal(plant, q, qd, slip, torque, h, ALONG_DIRECTION, direction)
        q1, qd1, _ = rk4(plant, q, qd, slip, torque, crossing)
        q[:] = project_position(plant, q1, drift)[0]
        qd[:] = project_velocity(holding_rows(plant, q), qd1)
        _add_reversal(reversals, start + crossing)
        slip[:] = slip_at_rest(plant, q, qd, torque)
        if not slip.any():
            q[:], qd[:] = hold(plant, q, qd, torque, h - crossing, drift)
            return PROCEED
        q1, qd1, _ = rk4(plant, q, qd, slip, torque, h - crossing)
    q[:], rows = project_position(plant, q1, drift)
    qd[:] = project_velocity(rows, qd1)
    terms = stage_terms(plant, q, np.zeros_like(q), np.zeros(0), KINEMATICS)
    velocity = matvec(terms.jacobian, qd)
    if length(velocity[:held]) < plant.stick_speed:
        qd[:] = project_velocity(holding_rows(plant, q), qd)
        _add_reversal(reversals, start + h)
        slip[:] = slip_at_rest(plant, q, qd, torque)
    else:
        slip[:] = sliding_direction(plant, terms.task_jacobian, velocity, slip)
    return PROCEED


@kernel
def _add_reversal(reversals: np.ndarray, time: float) -> None:
    """Append ``time`` to the record reversals[1 : 1 + count], count = reversals[0]."""
    count = int(reversals[0])
    reversals[1 + count] = time
    reversals[0] = count + 1
