"""What a wrist force sensor reads, and the contact force F of (3) recovered from it.

A wrist sensor measures the force the environment exerts on the tool, -F, expressed in
its own frame, which turns with the tool: R_sensor = R_tool(q) R(mounting_angle). Two
frames are understood: the sensor frame (this conversion) and the task frame (a reading
already expressed as F on the surface, as a driver publishing in the world frame would).
"""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.models.robot_model import RobotModel


def planar_rotation(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def sensor_rotation(model: RobotModel, q: np.ndarray, mounting_angle: float) -> np.ndarray:
    """Orientation of the sensor frame in the task frame."""
    return model.tool_rotation(q) @ planar_rotation(mounting_angle)


def sensor_reading(model: RobotModel, q: np.ndarray, contact_force: np.ndarray, mounting_angle: float) -> np.ndarray:
    """The force a wrist sensor reports for the contact force F: -F in the sensor frame."""
    return -(sensor_rotation(model, q, mounting_angle).T @ contact_force)


def contact_force_from_sensor(
    model: RobotModel, q: np.ndarray, reading: np.ndarray, mounting_angle: float
) -> np.ndarray:
    """Inverse of sensor_reading: F of (3) in the task frame."""
    return -(sensor_rotation(model, q, mounting_angle) @ reading)
