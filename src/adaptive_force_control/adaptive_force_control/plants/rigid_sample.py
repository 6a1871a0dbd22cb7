"""One sample of the rigid plant in one compiled call: every substep, every RK4 stage, the events.

Coulomb friction at velocity reversal is resolved as an event, not by the sign of a
floating-point velocity: when the sliding velocity crosses zero inside a substep the
crossing time is located, the velocity is set to exactly zero, and the plant either
sticks (if the static force needed lies inside the friction cone) or slides off in the
one direction consistent with the resulting acceleration. While stuck the state is at
rest and the stick condition is re-tested at every substep. With more than one motion
coordinate the substep is ``spatial_friction``'s.
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.compiled import kernel
from adaptive_force_control.plants.constrained_motion import (
    ALONG_SLIP,
    geometry,
    locate_reversal,
    motion_velocity,
    project_position,
    project_velocity,
    rk4,
    sliding_solve,
    static_force,
)
from adaptive_force_control.plants.constrained_system import dot
from adaptive_force_control.plants.spatial_friction import (
    CONTACT_LOST,
    PROCEED,
    _add_reversal,
    contact_lost,
    length,
    sliding_direction,
    slip_at_rest,
    solve_stuck,
    spatial_substep,
)
from adaptive_force_control.plants.stage_terms import KINEMATICS, PlantConstants, constants_of, stage_terms
from adaptive_force_control.small_linalg import matvec, smallest_singular_value

#: what advance reports besides PROCEED and CONTACT_LOST: the configuration check after the sample failed
SINGULAR = 2
WORKSPACE = 3


@kernel
def stuck(plant: PlantConstants, slip: np.ndarray) -> bool:
    return plant.has_friction and not slip.any()


@kernel
def planar_slip_at_rest(plant: PlantConstants, q: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """Sliding direction starting from rest (one motion coordinate): stick inside the friction cone, else slide."""
    zero = np.zeros(q.shape[0] - plant.constraints)
    if not plant.has_friction:
        return zero
    _, normal, tangential = static_force(plant, q, torque)
    if length(tangential) <= np.sum(plant.mu * np.abs(normal)):
        return zero
    qd = np.zeros_like(q)
    for direction in (1.0, -1.0):
        slip = np.full(1, direction)
        qdd = sliding_solve(plant, q, qd, slip, torque)[0]
        if dot(motion_velocity(plant, q, qdd), slip) > 0.0:
            return slip
    return zero


@kernel
def planar_substep(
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
    """One substep with one-coordinate friction events (module docstring); updates q, qd, slip in place."""
    if stuck(plant, slip):
        slip[:] = planar_slip_at_rest(plant, q, torque)
        if stuck(plant, slip):
            return CONTACT_LOST if contact_lost(plant, static_force(plant, q, torque)[1], report) else PROCEED
    q1, qd1, normal = rk4(plant, q, qd, slip, torque, h)
    if contact_lost(plant, normal, report):
        return CONTACT_LOST
    if plant.has_friction and dot(motion_velocity(plant, q1, qd1), slip) < 0.0:
        crossing = locate_reversal(plant, q, qd, slip, torque, h, ALONG_SLIP, slip)
        q1, qd1, _ = rk4(plant, q, qd, slip, torque, crossing)
        q1 = project_position(plant, q1, drift)[0]
        qd1 = np.zeros_like(qd1)
        _add_reversal(reversals, start + crossing)
        q[:], qd[:] = q1, qd1
        slip[:] = planar_slip_at_rest(plant, q1, torque)
        if not stuck(plant, slip):
            q1, qd1, _ = rk4(plant, q1, qd1, slip, torque, h - crossing)
    q[:], rows = project_position(plant, q1, drift)
    qd[:] = project_velocity(rows, qd1)
    return PROCEED


@kernel
def _configuration(plant: PlantConstants, q: np.ndarray) -> tuple[float, np.ndarray]:
    r, jq = geometry(plant, q)
    return smallest_singular_value(jq), r[plant.constraints :]


@kernel
def _configuration_fault(plant: PlantConstants, q: np.ndarray) -> int:
    smallest, motion = _configuration(plant, q)
    if smallest < plant.min_singular_value:
        return SINGULAR
    if (motion < plant.lower).any() or (motion > plant.upper).any():
        return WORKSPACE
    return PROCEED


# ---------------------------------------------------- entry points (``constants``: tuple(PlantConstants))
@kernel
def configuration(constants: tuple, q: np.ndarray) -> tuple[float, np.ndarray]:
    """sigma_min(J_q) and r_p at q (what the check after each sample looks at)."""
    return _configuration(constants_of(constants), q)


@kernel
def configuration_fault(constants: tuple, q: np.ndarray) -> int:
    """SINGULAR when J_q is singular at q, WORKSPACE when r_p left the surface's range, else PROCEED."""
    return _configuration_fault(constants_of(constants), q)


@kernel
def advance(
    constants: tuple,
    q: np.ndarray,
    qd: np.ndarray,
    slip: np.ndarray,
    torque: np.ndarray,
    start: float,
    duration: float,
    substeps: int,
    drift: np.ndarray,
    reversals: np.ndarray,
    report: np.ndarray,
) -> int:
    """Hold ``torque`` for ``duration`` in ``substeps`` RK4 steps from ``start``, then check the configuration.

    q, qd, slip, drift (the largest constraint drift removed), reversals (count, then times) and
    report (lambda when the contact is lost) are updated in place; returns PROCEED, CONTACT_LOST,
    SINGULAR or WORKSPACE (the state is then where the fault was found).
    """
    plant = constants_of(constants)
    h = duration / substeps
    for index in range(substeps):
        if plant.spatial:
            status = spatial_substep(plant, q, qd, slip, torque, start + index * h, h, drift, reversals, report)
        else:
            status = planar_substep(plant, q, qd, slip, torque, start + index * h, h, drift, reversals, report)
        if status != PROCEED:
            return status
    return _configuration_fault(plant, q)


@kernel
def contact_force(
    constants: tuple, q: np.ndarray, qd: np.ndarray, slip: np.ndarray, torque: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The Cartesian contact force F of (3) and lambda at a state, under ``torque``."""
    plant = constants_of(constants)
    if stuck(plant, slip) and plant.spatial:
        _, force, normal, _ = solve_stuck(plant, q, qd, torque)
        return force, normal
    if stuck(plant, slip):
        force, normal, _ = static_force(plant, q, torque)
        return force, normal
    _, normal, directions = sliding_solve(plant, q, qd, slip, torque)
    return matvec(directions, normal), normal


@kernel
def initial_slip(constants: tuple, q: np.ndarray, qd: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """Sliding direction of a state (zero without friction, where it plays no part)."""
    plant = constants_of(constants)
    if plant.spatial:
        terms = stage_terms(plant, q, np.zeros_like(q), np.zeros(0), KINEMATICS)
        velocity = matvec(terms.jacobian, qd)
        if length(velocity[: plant.held]) == 0.0:
            return slip_at_rest(plant, q, qd, torque)
        return sliding_direction(plant, terms.task_jacobian, velocity, np.zeros(0))
    velocity = motion_velocity(plant, q, qd)
    speed = length(velocity)
    if speed == 0.0 or not plant.has_friction:
        return planar_slip_at_rest(plant, q, torque)
    return velocity / speed


@kernel
def motion_velocity_at(constants: tuple, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """dr_p/dt at a joint state."""
    return motion_velocity(constants_of(constants), q, qd)
