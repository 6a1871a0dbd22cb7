"""Property 6 of the paper: when H of (11) is positive definite, and the force gain's bound it sets."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from adaptive_force_control.control.task_space import task_inertia, task_kinematics
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface


def force_coupling_peak(
    model: RobotModel,
    surface: ConstraintSurface,
    parameters: np.ndarray,
    states: Iterable[tuple[np.ndarray, np.ndarray]],
) -> float:
    """sup lambda_max(M_12 M_22^-1 M_21) of M(r) over the given joint states (q, dq/dt) on the surface.

    H of (11) is s.p.d. (Property 6) exactly when (I + G_f) K_f^-1 - M_12 M_22^-1 M_21 > 0,
    so for one constraint K_f < (1 + G_f) / this peak. (The proof's sufficient bound
    1 / sup lambda_max(M(r)) is stricter and would reject the paper's K_f = 0.04.)
    """
    m = surface.constraint_count
    peak = 0.0
    for q, qd in states:
        inertia = task_inertia(model, task_kinematics(model, surface, q, qd), parameters)
        coupling = inertia[:m, m:] @ np.linalg.solve(inertia[m:, m:], inertia[m:, :m])
        peak = max(peak, float(np.linalg.eigvalsh(coupling)[-1]))
    return peak
