"""What every plant shares: the measurement it reports, the faults that end a run, a state on the surface."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive_force_control import small_linalg
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface


class PlantFaultError(RuntimeError):
    """The simulated run cannot continue; ``time`` says when."""

    def __init__(self, time: float, message: str):
        super().__init__(f"t = {time:.4f} s: {message}")
        self.time = time


class ContactLostError(PlantFaultError):
    """The contact force changed sign: the end effector would leave the surface."""


class WorkspaceError(PlantFaultError):
    """The end effector left the part of the surface the run is defined on."""


@dataclass(slots=True)
class PlantMeasurement:
    """What the sensors report at one sample (SI units)."""

    time: float
    position: np.ndarray  # q
    velocity: np.ndarray  # dq/dt
    contact_force: np.ndarray  # F of (3), Cartesian, exerted by the robot on the surface
    normal_force: np.ndarray  # lambda
    applied_torque: np.ndarray  # torque held over the previous sample


def state_on_surface(
    model: RobotModel,
    surface: ConstraintSurface,
    motion_coordinates: np.ndarray,
    motion_velocity: np.ndarray,
    elbow: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint position and velocity with r_f = 0, r_p and dr_p/dt as given."""
    x = surface.point(np.asarray(motion_coordinates, dtype=float))
    q = model.inverse_kinematics(x, elbow)
    jq = surface.task_jacobian(x) @ model.jacobian(q)
    rd = np.concatenate([np.zeros(surface.constraint_count), np.asarray(motion_velocity, dtype=float)])
    return q, small_linalg.solve(jq, rd)
