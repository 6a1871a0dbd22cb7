"""What a wrist force sensor reads, and the contact force F of (3) recovered from it.

A wrist sensor measures the force the environment exerts on the tool, -F, expressed in
its own frame, which turns with the tool: R_sensor = R_tool(q) R_z(mounting_angle). Two
frames are understood: the sensor frame (this conversion) and the task frame (a reading
already expressed as F on the surface, as a driver publishing in the world frame would).

F of (3) is dual to the end-effector coordinates x = [p; theta]: its first
``position_dimension`` entries are the Cartesian force at the tool point and the rest
(dual to the orientation coordinates) are zero for a point contact at the tool point, so
a reading holds the force part only (2 entries planar, 3 spatial).

The conversions are compiled: for an analytic model one call does the tool rotation with them;
a URDF arm's tool rotation comes from its own (pinocchio) method and is passed in.
"""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.compiled import kernel
from adaptive_force_control.models.model_kernels import model_tool_rotation
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.small_linalg import matmul, matvec, matvec_transposed


@kernel
def mounting_rotation(angle: float, dimension: int) -> np.ndarray:
    """Rotation by ``angle`` about z, as a 2x2 (planar) or 3x3 matrix."""
    c, s = math.cos(angle), math.sin(angle)
    rotation = np.eye(dimension)
    rotation[0, 0] = c
    rotation[0, 1] = -s
    rotation[1, 0] = s
    rotation[1, 1] = c
    return rotation


@kernel
def sensor_rotation_of(tool_rotation: np.ndarray, mounting_angle: float) -> np.ndarray:
    """R_sensor = R_tool R_z(mounting_angle): the sensor frame's orientation in the task frame."""
    return matmul(tool_rotation, mounting_rotation(mounting_angle, tool_rotation.shape[0]))


@kernel
def reading_of(tool_rotation: np.ndarray, mounting_angle: float, contact_force: np.ndarray) -> np.ndarray:
    """-R_sensor^T F: what the sensor reads for the contact force F (its first d entries, the force part)."""
    rotation = sensor_rotation_of(tool_rotation, mounting_angle)
    return -matvec_transposed(rotation, contact_force[: rotation.shape[0]])


@kernel
def force_of(tool_rotation: np.ndarray, mounting_angle: float, reading: np.ndarray, dof: int) -> np.ndarray:
    """F of (3) from a reading, -R_sensor reading, zero in the orientation entries (``dof`` entries in all)."""
    rotation = sensor_rotation_of(tool_rotation, mounting_angle)
    contact_force = np.zeros(dof)
    contact_force[: rotation.shape[0]] = -matvec(rotation, reading)
    return contact_force


@kernel
def model_reading(
    kind: int, params: np.ndarray, q: np.ndarray, mounting_angle: float, contact_force: np.ndarray
) -> np.ndarray:
    """reading_of with the tool rotation of an analytic model (models.model_kernels)."""
    return reading_of(model_tool_rotation(kind, params, q), mounting_angle, contact_force)


@kernel
def model_force(kind: int, params: np.ndarray, q: np.ndarray, mounting_angle: float, reading: np.ndarray) -> np.ndarray:
    """force_of with the tool rotation of an analytic model (models.model_kernels)."""
    return force_of(model_tool_rotation(kind, params, q), mounting_angle, reading, q.shape[0])


def _floats(values: np.ndarray) -> np.ndarray:
    """``values`` as a float64 array (one kernel signature whatever the caller passes)."""
    return np.asarray(values, dtype=np.float64)


def sensor_reading(model: RobotModel, q: np.ndarray, contact_force: np.ndarray, mounting_angle: float) -> np.ndarray:
    """The force a wrist sensor reports for the contact force F: -F in the sensor frame."""
    kind = model.kernel_kind
    if kind is not None:
        return model_reading(kind, model.kernel_parameters, _floats(q), float(mounting_angle), _floats(contact_force))
    return reading_of(_floats(model.tool_rotation(q)), float(mounting_angle), _floats(contact_force))


def warm_up(model: RobotModel, mounting_angle: float) -> None:
    """Load (or compile) the conversions' kernels for ``model`` now, before a loop needs them: each once on zeros."""
    zeros = np.zeros(model.dof)
    sensor_reading(model, zeros, zeros, mounting_angle)
    contact_force_from_sensor(model, zeros, zeros[: model.position_dimension], mounting_angle)


def contact_force_in_task_space(model: RobotModel, force: np.ndarray) -> np.ndarray:
    """F of (3) from its Cartesian force part (zero in the orientation entries)."""
    contact_force = np.zeros(model.dof)
    contact_force[: model.position_dimension] = force
    return contact_force


def contact_force_from_sensor(
    model: RobotModel, q: np.ndarray, reading: np.ndarray, mounting_angle: float
) -> np.ndarray:
    """Inverse of sensor_reading: F of (3) in the task frame."""
    kind = model.kernel_kind
    if kind is not None:
        return model_force(kind, model.kernel_parameters, _floats(q), float(mounting_angle), _floats(reading))
    return force_of(_floats(model.tool_rotation(q)), float(mounting_angle), _floats(reading), model.dof)
