"""The model's and the surface's terms at one state, as the compiled plant asks for them.

The compiled plant (``constrained_motion``, ``spatial_friction``, ``rigid_sample``) needs, at
each state it visits, x, J, dJ/dt of the robot (eq. 1's kinematics), M(q, beta), C qd + g and g,
and the surface's r, J_x, dJ_x/dt (eqs. 4 and 6) and friction directions W (eq. 3). A plant's
``PlantConstants`` say where they come from: the robot's and the surface's own methods, reached
from compiled code by one object-mode call per state (a URDF arm's pinocchio terms are C++ calls
made from Python; the kernels do the algebra around them).
"""

from __future__ import annotations

import warnings
import weakref
from typing import NamedTuple

import numba
import numpy as np

from adaptive_force_control.compiled import kernel
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface

#: what a request asks for (bits): x, J, r, J_x; dJ/dt and dJ_x/dt; M and C qd + g; g; W
KINEMATICS = 1
RATES = 2
DYNAMICS = 4
GRAVITY = 8
FRICTION = 16

# the object-mode call below holds the GIL for its pinocchio or numpy calls: numba says so at compile time
warnings.filterwarnings("ignore", "Code running in object mode won't allow parallel execution", numba.NumbaWarning)

_REGISTRY: dict[int, tuple[RobotModel, ConstraintSurface, np.ndarray]] = {}


class PlantConstants(NamedTuple):
    """What the compiled plant knows of its robot, surface and contact (fixed over a run)."""

    handle: int  # the registry entry of the robot and surface (see register)
    beta: np.ndarray  # the true parameters
    mu: np.ndarray  # the true friction coefficients, one per constraint
    has_friction: bool
    spatial: bool  # 2-D friction (more than one motion coordinate, see spatial_friction)
    unilateral: bool
    stick_speed: float
    constraints: int  # m
    held: int  # position_dimension: the contact point's coordinates in x
    lower: np.ndarray  # r_p's range over which the surface exists
    upper: np.ndarray
    min_singular_value: float


class StageTerms(NamedTuple):
    """The terms at one state (zeros where a request did not ask for them)."""

    x: np.ndarray
    jacobian: np.ndarray  # J
    jacobian_dot: np.ndarray  # dJ/dt
    r: np.ndarray
    task_jacobian: np.ndarray  # J_x
    task_jacobian_dot: np.ndarray  # dJ_x/dt
    inertia: np.ndarray  # M(q, beta)
    bias: np.ndarray  # C(q, qd) qd + g(q)
    gravity: np.ndarray  # g(q)
    friction: np.ndarray  # W(x, slip), (n, m)


def register(owner: object, model: RobotModel, surface: ConstraintSurface, beta: np.ndarray) -> int:
    """The handle through which compiled code reaches ``model`` and ``surface``; dropped with ``owner``."""
    handle = id(owner)
    _REGISTRY[handle] = (model, surface, beta)
    weakref.finalize(owner, _REGISTRY.pop, handle, None)
    return handle


def _fill(handle: int, q: np.ndarray, qd: np.ndarray, slip: np.ndarray, what: int, terms: StageTerms) -> None:
    """Fill ``terms`` at (q, qd, slip) from the registered robot's and surface's methods."""
    model, surface, beta = _REGISTRY[handle]
    if what & RATES:
        x, jacobian, jacobian_dot = model.kinematics(q, qd)
        r, task_jacobian, task_jacobian_dot = surface.task_frame(x, jacobian @ qd)
        for target, value in zip(
            terms[:6], (x, jacobian, jacobian_dot, r, task_jacobian, task_jacobian_dot), strict=True
        ):
            target[...] = value
    elif what & KINEMATICS:
        terms.x[...] = x = model.forward_kinematics(q)
        terms.jacobian[...] = model.jacobian(q)
        terms.r[...] = surface.task_coordinates(x)
        terms.task_jacobian[...] = surface.task_jacobian(x)
    if what & DYNAMICS:
        terms.inertia[...] = model.inertia(q, beta)
        terms.bias[...] = model.bias_forces(q, qd, beta)
    if what & GRAVITY:
        terms.gravity[...] = model.gravity(q, beta)
    if what & FRICTION:
        terms.friction[...] = surface.friction_directions(terms.x, slip, terms.task_jacobian)


@kernel
def stage_terms(plant: PlantConstants, q: np.ndarray, qd: np.ndarray, slip: np.ndarray, what: int) -> StageTerms:
    """The terms ``what`` asks for at (q, qd, slip) (RATES brings KINEMATICS along; FRICTION needs KINEMATICS)."""
    n, m = q.shape[0], plant.constraints
    terms = StageTerms(
        np.zeros(n),
        np.zeros((n, n)),
        np.zeros((n, n)),
        np.zeros(n),
        np.zeros((n, n)),
        np.zeros((n, n)),
        np.zeros((n, n)),
        np.zeros(n),
        np.zeros(n),
        np.zeros((n, m)),
    )
    handle = plant.handle
    with numba.objmode():
        _fill(handle, q, qd, slip, what, terms)
    return terms
