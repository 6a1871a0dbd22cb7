"""The controller's step for a model without a kernel kind: compiled kernels around the model's own calls.

A URDF arm (a model with ``frame_terms``, models.urdf_robot.UrdfRobot) makes only pinocchio's
calls from Python: its tool frame's placement and Jacobians (one kinematics pass), then the four
regressor evaluations of the two row blocks of Y_beta (15); step_kernels.frame_step_front and
frame_step_back do all the algebra. Any other model gives x, J, dJ/dt and its regressors through
its methods, between step_kernels.step_front and step_back.
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.control import step_kernels
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface


def split_step(
    model: RobotModel,
    surface: ConstraintSurface,
    q: np.ndarray,
    qd: np.ndarray,
    force: np.ndarray,
    references: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    configuration: tuple[np.ndarray, np.ndarray, np.ndarray],
    memory: np.ndarray,
    counts: np.ndarray,
    interval: float,
) -> np.ndarray:
    """The output array of one sample (step_kernels.OUTPUT_SIZES); ``memory`` and ``counts`` updated.

    q, qd, force and ``references`` (r_pd, dr_pd, d2r_pd, lambda_d) are C-contiguous float64 arrays;
    ``configuration`` is the controller's (gains, settings, bounds).
    """
    gains, settings, bounds = configuration
    surface_terms = (surface.kernel_kind, surface.kernel_parameters)
    if getattr(model, "frame_terms", None) is None:
        x, jacobian, jacobian_dot = model.kinematics(q, qd)
        front = step_kernels.step_front(
            *surface_terms, _floats(x), _floats(jacobian), _floats(jacobian_dot), qd, force, *references,
            gains, settings, bounds, memory, counts, interval,
        )  # fmt: skip
        out, regular, jq, jq_inv, friction_torque, y_mu, a1, v1, a2, v2 = front
        if regular:
            motion_rows, other_rows = _floats(model.regressor(q, qd, a1, v1)), _floats(model.regressor(q, qd, a2, v2))
            step_kernels.step_back(
                out, jq, jq_inv, friction_torque, y_mu, motion_rows, other_rows, references[3], gains, settings, memory
            )
        return out
    frame = model.frame_terms(q, qd, True)
    out, regular, jq, jq_inv, friction_torque, y_mu, motion, other = step_kernels.frame_step_front(
        model.coordinates == "pose", model.reference_transposed, *frame, *surface_terms, qd, force, *references,
        gains, settings, bounds, memory, counts, interval,
    )  # fmt: skip
    if regular:
        dynamics = model.dynamics
        motion_terms = (*dynamics.regressor_terms(q, *motion, True), motion[1])
        other_terms = (*dynamics.regressor_terms(q, *other, True), other[1])
        step_kernels.frame_step_back(
            out, jq, jq_inv, friction_torque, y_mu, motion_terms, other_terms, dynamics.parameter_map,
            references[3], gains, settings, memory,
        )  # fmt: skip
    return out


def warm_up_back(
    model: RobotModel, configuration: tuple[np.ndarray, np.ndarray, np.ndarray], memory: np.ndarray, m: int, size: int
) -> None:
    """Compile (or load) the back half of split_step on synthetic inputs, on a copy of ``memory``: a warm-up
    step at a singular configuration stops before it. m constraints; ``size`` that of the output array."""
    gains, settings, _ = configuration
    n = model.dof
    zeros, square = np.zeros(n), np.eye(n)
    k = settings.shape[0] - step_kernels.SETTINGS_HEAD
    out = np.zeros(size)
    if getattr(model, "frame_terms", None) is None:
        rows = np.zeros((n, k))
        step_kernels.step_back(
            out, square, square, zeros, np.zeros((n, m)), rows, rows.copy(), np.zeros(m), gains, settings, memory.copy()
        )
        return
    dynamics = model.dynamics
    polarized = dynamics.regressor_terms(np.full(n, 0.3), True, 4.0, np.ones(n), zeros, -np.ones(n), True)
    terms = (*polarized, 4.0)
    step_kernels.frame_step_back(
        out, square, square, zeros, np.zeros((n, m)), terms, terms, dynamics.parameter_map, np.zeros(m),
        gains, settings, memory.copy(),
    )  # fmt: skip


def _floats(values: np.ndarray) -> np.ndarray:
    """``values`` as a C-contiguous float64 array: one kernel signature, whatever the caller passes."""
    return np.ascontiguousarray(values, dtype=np.float64)
