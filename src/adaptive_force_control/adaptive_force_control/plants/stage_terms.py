"""The model's and the surface's terms at one state, as the compiled plant asks for them.

The compiled plant (``constrained_motion``, ``spatial_friction``, ``rigid_sample``) needs, at
each state it visits, x, J, dJ/dt of the robot (eq. 1's kinematics), M(q, beta), C qd + g and g,
and the surface's r, J_x, dJ_x/dt (eqs. 4 and 6) and friction directions W (eq. 3). A plant's
``PlantConstants`` say where they come from: the surface's kernels (``surface_kernels``), the
robot's kernels (``model_kernels``) when it has a kernel kind (the SCARA: the whole sample is then
compiled code), else the robot's own methods, reached by one object-mode call per state (a URDF
arm's pinocchio terms are C++ calls made from Python; the kernels do the algebra around them).
"""

from __future__ import annotations

import weakref
from typing import NamedTuple

import numpy as np

from adaptive_force_control import compiled
from adaptive_force_control.compiled import kernel, objmode
from adaptive_force_control.models.model_kernels import model_bias_forces, model_inertia, model_kinematics
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.small_linalg import matvec
from adaptive_force_control.surfaces.surface_kernels import surface_friction_directions, surface_task_frame

#: the model kind of a robot without kernels (its terms come from its Python methods)
PYTHON_MODEL = -1
#: what a request asks for (bits): x, J, r, J_x; dJ/dt and dJ_x/dt; M and C qd + g; g; W
KINEMATICS = 1
RATES = 2
DYNAMICS = 4
GRAVITY = 8
FRICTION = 16

_REGISTRY: dict[int, tuple[RobotModel, np.ndarray]] = {}


class PlantConstants(NamedTuple):
    """What the compiled plant knows of its robot, surface and contact (fixed over a run)."""

    model_kind: int  # models.model_kernels' kind, or PYTHON_MODEL
    model_parameters: np.ndarray
    surface_kind: int  # surfaces.surface_kernels' kind
    surface_parameters: np.ndarray
    handle: int  # the registry entry of a PYTHON_MODEL robot (see register)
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
    #: a cache, not a constant: the last x(q), J(q) a PYTHON_MODEL robot gave, [valid, q, x, J (row major)]
    memo: np.ndarray


@kernel
def constants_of(raw: tuple) -> PlantConstants:
    """The PlantConstants of ``tuple(constants)``: Python hands the compiled entry points a plain
    tuple (numba types it several times faster than a named one at every call)."""
    return PlantConstants(
        raw[0], raw[1], raw[2], raw[3], raw[4], raw[5], raw[6], raw[7],
        raw[8], raw[9], raw[10], raw[11], raw[12], raw[13], raw[14], raw[15], raw[16],
    )  # fmt: skip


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


def register(owner: object, model: RobotModel, beta: np.ndarray) -> int:
    """The handle through which compiled code reaches a robot's Python methods; dropped with ``owner``.

    Compiled code reaches them in object mode, which the ahead-of-time library cannot run (its code
    has no Python environment): from here on this process's kernels are compiled just in time.
    """
    compiled.just_in_time()
    handle = id(owner)
    _REGISTRY[handle] = (model, beta)
    weakref.finalize(owner, _REGISTRY.pop, handle, None)
    return handle


def memo_buffer(dof: int) -> np.ndarray:
    """An empty PlantConstants.memo for a robot of ``dof`` joints."""
    return np.zeros(1 + 2 * dof + dof * dof)


def _fill(handle: int, q: np.ndarray, qd: np.ndarray, what: int, out: np.ndarray) -> None:
    """Write the registered robot's terms at (q, qd) into ``out``: x, J, dJ/dt, M, C qd + g, g (matrices
    row major; one flat array is the cheapest value to hand from compiled code to Python and back)."""
    model, beta = _REGISTRY[handle]
    n = q.shape[0]
    size = n * n
    if what & RATES:
        x, jacobian, jacobian_dot = model.kinematics(q, qd)
        out[n + size : n + 2 * size] = jacobian_dot.ravel()
    else:
        x, jacobian = model.forward_kinematics(q), model.jacobian(q)
    out[:n] = x
    out[n : n + size] = jacobian.ravel()
    if what & DYNAMICS:
        out[n + 2 * size : n + 3 * size] = model.inertia(q, beta).ravel()
        out[n + 3 * size : 2 * n + 3 * size] = model.bias_forces(q, qd, beta)
    if what & GRAVITY:
        out[2 * n + 3 * size :] = model.gravity(q, beta)


@kernel
def _matrix(values: np.ndarray, start: int, n: int) -> np.ndarray:
    """The n x n matrix stored row major in values[start:]."""
    matrix = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            matrix[i, j] = values[start + i * n + j]
    return matrix


@kernel
def _python_robot(plant: PlantConstants, q: np.ndarray, qd: np.ndarray, what: int) -> tuple:
    """x, J, dJ/dt, M, C qd + g, g of a PYTHON_MODEL robot: one object-mode call, or the memo for x, J."""
    n, memo = q.shape[0], plant.memo
    size = n * n
    out = np.zeros(3 * n + 3 * size)
    if what == KINEMATICS and memo[0] == 1.0 and np.all(memo[1 : 1 + n] == q):
        out[: n + size] = memo[1 + n :]
    else:
        handle = plant.handle
        with objmode():
            _fill(handle, q, qd, what, out)
        memo[0] = 1.0
        memo[1 : 1 + n] = q
        memo[1 + n :] = out[: n + size]
    return (
        out[:n].copy(),
        _matrix(out, n, n),
        _matrix(out, n + size, n),
        _matrix(out, n + 2 * size, n),
        out[n + 3 * size : 2 * n + 3 * size].copy(),
        out[2 * n + 3 * size :].copy(),
    )


@kernel
def stage_terms(plant: PlantConstants, q: np.ndarray, qd: np.ndarray, slip: np.ndarray, what: int) -> StageTerms:
    """The terms ``what`` asks for at (q, qd, slip) (KINEMATICS always; RATES adds the time derivatives)."""
    n, m = q.shape[0], plant.constraints
    zero = np.zeros((n, n))
    if plant.model_kind == PYTHON_MODEL:
        x, jacobian, jacobian_dot, inertia, bias, gravity = _python_robot(plant, q, qd, what)
    else:
        kind, parameters, beta = plant.model_kind, plant.model_parameters, plant.beta
        x, jacobian, jacobian_dot = model_kinematics(kind, parameters, q, qd)
        inertia, bias, gravity = zero, np.zeros(n), np.zeros(n)
        if what & DYNAMICS:
            inertia, bias = model_inertia(kind, parameters, q, beta), model_bias_forces(kind, parameters, q, qd, beta)
        if what & GRAVITY:  # g(q) = C(q, 0) 0 + g(q)
            gravity = model_bias_forces(kind, parameters, q, np.zeros(n), beta)
    r, task_jacobian, task_jacobian_dot = surface_task_frame(
        plant.surface_kind, plant.surface_parameters, x, matvec(jacobian, qd)
    )
    friction = np.zeros((n, m))
    if what & FRICTION:
        friction = surface_friction_directions(plant.surface_kind, plant.surface_parameters, x, slip, task_jacobian)
    return StageTerms(x, jacobian, jacobian_dot, r, task_jacobian, task_jacobian_dot, inertia, bias, gravity, friction)
