"""What a wrist force sensor reads, and the contact force F of (3) recovered from it.

A wrist sensor measures the force the environment exerts on the tool, -F, expressed in
its own frame, which turns with the tool: R_sensor = R_tool(q) R_z(mounting_angle). Two
frames are understood: the sensor frame (this conversion) and the task frame (a reading
already expressed as F on the surface, as a driver publishing in the world frame would).

F of (3) is dual to the end-effector coordinates x = [p; theta]: its first
``position_dimension`` entries are the Cartesian force at the tool point and the rest
(dual to the orientation coordinates) are zero for a point contact at the tool point, so
a reading holds the force part only (2 entries planar, 3 spatial).
"""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.models.robot_model import RobotModel


def mounting_rotation(angle: float, dimension: int) -> np.ndarray:
    """Rotation by ``angle`` about z, as a 2x2 (planar) or 3x3 matrix."""
    c, s = math.cos(angle), math.sin(angle)
    rotation = np.eye(dimension)
    rotation[:2, :2] = [[c, -s], [s, c]]
    return rotation


def sensor_rotation(model: RobotModel, q: np.ndarray, mounting_angle: float) -> np.ndarray:
    """Orientation of the sensor frame in the task frame."""
    return model.tool_rotation(q) @ mounting_rotation(mounting_angle, model.position_dimension)


def sensor_reading(model: RobotModel, q: np.ndarray, contact_force: np.ndarray, mounting_angle: float) -> np.ndarray:
    """The force a wrist sensor reports for the contact force F: -F in the sensor frame."""
    rotation = sensor_rotation(model, q, mounting_angle)
    return -(rotation.T @ contact_force[: model.position_dimension])


def contact_force_in_task_space(model: RobotModel, force: np.ndarray) -> np.ndarray:
    """F of (3) from its Cartesian force part (zero in the orientation entries)."""
    contact_force = np.zeros(model.dof)
    contact_force[: model.position_dimension] = force
    return contact_force


def contact_force_from_sensor(
    model: RobotModel, q: np.ndarray, reading: np.ndarray, mounting_angle: float
) -> np.ndarray:
    """Inverse of sensor_reading: F of (3) in the task frame."""
    return contact_force_in_task_space(model, -(sensor_rotation(model, q, mounting_angle) @ reading))
