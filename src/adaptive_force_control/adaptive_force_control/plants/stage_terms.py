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
from adaptive_force_control.models.urdf_kernels import tool_terms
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
#: the form of the kinematics a PYTHON_MODEL robot gives (see _fill): x, J, dJ/dt; a URDF tool frame's terms
READY, FRAME_PLANAR, FRAME_POSE = 0.0, 1.0, 2.0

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
    #: a cache, not a constant: the last x(q), J(q) a PYTHON_MODEL robot gave, [valid, q, x, J (row major)], then
    #: its last terms of a request for rates and dynamics, [valid, q, qd, x, J, dJ/dt, M, C qd + g]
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
    """An empty PlantConstants.memo for a robot of ``dof`` joints (see _python_robot)."""
    return np.zeros(2 + 6 * dof + 4 * dof * dof)


def _fill(handle: int, q: np.ndarray, qd: np.ndarray, what: int, out: np.ndarray) -> None:
    """Write the registered robot's terms at (q, qd) into ``out``: its form, its kinematics, then M, C qd + g
    and g (see _python_robot; one flat array is the cheapest value to hand from compiled code to Python and
    back; matrices row major). A robot with ``frame_terms`` (a URDF arm, urdf_robot.UrdfRobot) gives its tool
    frame's pinocchio terms (FRAME_PLANAR, FRAME_POSE: p, R_tool, R_ref^T, the frame's Jacobian and its time
    variation), which urdf_kernels.tool_terms turns into x, J, dJ/dt in compiled code; any other robot gives
    x, J, dJ/dt themselves (READY)."""
    model, beta = _REGISTRY[handle]
    n = q.shape[0]
    size = n * n
    dynamics = out.shape[0] - size - 2 * n
    rates = bool(what & RATES)
    frame_terms = getattr(model, "frame_terms", None)
    if frame_terms is not None:
        translation, rotation, frame_jacobian, frame_jacobian_dot = frame_terms(q, qd, rates)
        out[0] = FRAME_POSE if model.coordinates == "pose" else FRAME_PLANAR
        out[1:4] = translation
        out[4:13] = rotation.ravel()
        out[13:22] = model.reference_transposed.ravel()
        out[22 : 22 + 6 * n] = frame_jacobian.ravel()
        if rates:
            out[22 + 6 * n : 22 + 12 * n] = frame_jacobian_dot.ravel()
    else:
        if rates:
            x, jacobian, jacobian_dot = model.kinematics(q, qd)
            out[1 + n + size : 1 + n + 2 * size] = jacobian_dot.ravel()
        else:
            x, jacobian = model.forward_kinematics(q), model.jacobian(q)
        out[0] = READY
        out[1 : 1 + n] = x
        out[1 + n : 1 + n + size] = jacobian.ravel()
    if what & DYNAMICS:
        out[dynamics : dynamics + size] = model.inertia(q, beta).ravel()
        out[dynamics + size : dynamics + size + n] = model.bias_forces(q, qd, beta)
    if what & GRAVITY:
        out[dynamics + size + n :] = model.gravity(q, beta)


@kernel
def _block(values: np.ndarray, start: int, rows: int, columns: int) -> np.ndarray:
    """The rows x columns matrix stored row major in values[start:]."""
    matrix = np.empty((rows, columns))
    for i in range(rows):
        for j in range(columns):
            matrix[i, j] = values[start + i * columns + j]
    return matrix


@kernel
def _python_terms(plant: PlantConstants, q: np.ndarray, qd: np.ndarray, what: int) -> np.ndarray:
    """The registered robot's terms at (q, qd) as _fill writes them: one object-mode call (nothing else here:
    numba runs the compiled code around an object-mode block slower when both share a function)."""
    n = q.shape[0]
    size = n * n
    out = np.zeros(1 + max(n + 2 * size, 21 + 12 * n) + size + 2 * n)  # the larger of _fill's two forms
    handle = plant.handle
    with objmode():
        _fill(handle, q, qd, what, out)
    return out


@kernel
def _python_robot(plant: PlantConstants, q: np.ndarray, qd: np.ndarray, what: int) -> tuple:
    """x, J, dJ/dt, M, C qd + g, g of a PYTHON_MODEL robot: one object-mode call, or the memo (plant.memo):
    x, J of the last configuration, and all the terms of the last request for rates and dynamics (the
    measurement's and the next RK4 step's first stage are at the same state).

    A URDF arm's tool frame terms become x, J, dJ/dt here (urdf_kernels.tool_terms).
    """
    n, memo = q.shape[0], plant.memo
    size = n * n
    full = 1 + 2 * n + size  # where the memo of the last rates-and-dynamics request starts
    if what == KINEMATICS and memo[0] == 1.0 and np.all(memo[1 : 1 + n] == q):
        x, jacobian, zero = memo[1 + n : 1 + 2 * n].copy(), _block(memo, 1 + 2 * n, n, n), np.zeros((n, n))
        return x, jacobian, zero, zero.copy(), np.zeros(n), np.zeros(n)
    complete = (what & (RATES | DYNAMICS)) == RATES | DYNAMICS and (what & GRAVITY) == 0
    same_state = np.all(memo[full + 1 : full + 1 + n] == q) and np.all(memo[full + 1 + n : full + 1 + 2 * n] == qd)
    if complete and memo[full] == 1.0 and same_state:
        at = full + 1 + 3 * n
        return (
            memo[full + 1 + 2 * n : at].copy(),
            _block(memo, at, n, n),
            _block(memo, at + size, n, n),
            _block(memo, at + 2 * size, n, n),
            memo[at + 3 * size : at + 3 * size + n].copy(),
            np.zeros(n),
        )
    out = _python_terms(plant, q, qd, what)
    dynamics = out.shape[0] - size - 2 * n
    if out[0] == READY:
        x, jacobian, jacobian_dot = out[1 : 1 + n].copy(), _block(out, 1 + n, n, n), _block(out, 1 + n + size, n, n)
    else:
        x, jacobian, jacobian_dot = tool_terms(
            out[0] == FRAME_POSE,
            _block(out, 13, 3, 3),
            out[1:4],
            _block(out, 4, 3, 3),
            _block(out, 22, 6, n),
            _block(out, 22 + 6 * n, 6, n),
            qd,
            (what & RATES) != 0,
        )
    inertia, bias = _block(out, dynamics, n, n), out[dynamics + size : dynamics + size + n].copy()
    memo[0] = 1.0
    memo[1 : 1 + n] = q
    memo[1 + n : 1 + 2 * n] = x
    for i in range(n):
        memo[1 + 2 * n + i * n : 1 + 3 * n + i * n] = jacobian[i]
    if complete:
        memo[full] = 1.0
        memo[full + 1 : full + 1 + n] = q
        memo[full + 1 + n : full + 1 + 2 * n] = qd
        at = full + 1 + 2 * n
        memo[at : at + n] = x
        at += n
        for i in range(n):
            memo[at + i * n : at + (i + 1) * n] = jacobian[i]
            memo[at + size + i * n : at + size + (i + 1) * n] = jacobian_dot[i]
            memo[at + 2 * size + i * n : at + 2 * size + (i + 1) * n] = inertia[i]
        memo[at + 3 * size : at + 3 * size + n] = bias
    return x, jacobian, jacobian_dot, inertia, bias, out[dynamics + size + n :].copy()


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
