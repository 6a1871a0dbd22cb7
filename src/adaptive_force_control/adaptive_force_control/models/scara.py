"""The direct-drive planar SCARA robot of Section 4, eq. (40)."""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.models.model_kernels import (
    SCARA,
    model_bias_forces,
    model_inertia,
    model_kinematics,
    model_regressor,
    model_tool_rotation,
)
from adaptive_force_control.models.robot_model import ELBOW_BRANCHES, RobotModel


def _floats(values: np.ndarray) -> np.ndarray:
    """``values`` as a float64 array (one kernel signature whatever the caller passes)."""
    return np.asarray(values, dtype=np.float64)


class ScaraRobot(RobotModel):
    """Two revolute joints in a horizontal plane (no gravity), eq. (40).

    beta = [m2 lc2 l1, m2 lc2^2 + I2, m1 lc1^2 + I1 + m2 l1^2 + m2 lc2^2 + I2].
    ``base_position`` is the base in the task frame; the paper's x = l1 C1 + l2 C12 - d
    is base_position = (-d, 0).
    """

    dof = 2
    parameter_count = 3
    position_dimension = 2
    parameter_names = ("m2*lc2*l1", "m2*lc2^2+I2", "m1*lc1^2+I1+m2*l1^2+m2*lc2^2+I2")

    def __init__(self, link_lengths: tuple[float, float], base_position: tuple[float, float]):
        self.l1, self.l2 = (float(v) for v in link_lengths)
        if self.l1 <= 0.0 or self.l2 <= 0.0:
            raise ValueError(f"link lengths must be positive, got {link_lengths}")
        self.base = np.array(base_position, dtype=float)
        #: the model's parameters for the compiled kernels (models.model_kernels), SCARA_PARAMETERS
        self.kernel_parameters = np.array([self.l1, self.l2, *self.base.tolist()])
        #: g(q) = 0 in the horizontal plane: the closed forms skip it unless a subclass gives one
        self._horizontal = type(self).gravity_basis is ScaraRobot.gravity_basis

    @property
    def kernel_kind(self) -> int | None:
        """models.model_kernels.SCARA; None for a subclass that adds gravity (the kernel knows g = 0 only)."""
        return SCARA if self._horizontal else None

    # The per-parameter bases are (40) as written; inertia, bias_forces, the regressor and the
    # kinematics are the same sums written out, compiled in models.model_kernels.

    def inertia_basis(self, q: np.ndarray) -> np.ndarray:
        c2 = math.cos(q[1])
        return np.array(
            [
                [[2.0 * c2, c2], [c2, 0.0]],
                [[0.0, 1.0], [1.0, 1.0]],
                [[1.0, 0.0], [0.0, 0.0]],
            ]
        )

    def coriolis_basis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        s2 = math.sin(q[1])
        basis = np.zeros((3, 2, 2))
        basis[0] = [[-qd[1] * s2, -(qd[0] + qd[1]) * s2], [qd[0] * s2, 0.0]]
        return basis

    def gravity_basis(self, q: np.ndarray) -> np.ndarray:
        return np.zeros((3, 2))

    def inertia(self, q: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """M(q) of (40): sum_i beta_i M_i(q)."""
        return model_inertia(SCARA, self.kernel_parameters, _floats(q), _floats(beta))

    def coriolis(self, q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """C(q, qd) of (40): sum_i beta_i C_i(q, qd)."""
        h = float(beta[0]) * math.sin(q[1])
        qd1, qd2 = qd.tolist()
        return np.array([[-h * qd2, -h * (qd1 + qd2)], [h * qd1, 0.0]])

    def bias_forces(self, q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + g(q) of (40) (g = 0 in the horizontal plane, unless gravity_basis says otherwise)."""
        coriolis = model_bias_forces(SCARA, self.kernel_parameters, _floats(q), _floats(qd), _floats(beta))
        return coriolis if self._horizontal else coriolis + self.gravity(q, beta)

    def regressor(
        self, q: np.ndarray, qd: np.ndarray, acceleration: np.ndarray, velocity: np.ndarray, gravity: bool = True
    ) -> np.ndarray:
        """Y(q, qd, a, w) of (40) in closed form: the bases above applied to a and w, plus g_i if asked."""
        y = model_regressor(
            SCARA, self.kernel_parameters, _floats(q), _floats(qd), _floats(acceleration), _floats(velocity), gravity
        )
        return y + self.gravity_basis(q).T if gravity and not self._horizontal else y

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        return self.kinematics(q, np.zeros(2))[0]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return self.kinematics(q, np.zeros(2))[1]

    def jacobian_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return self.kinematics(q, qd)[2]

    def kinematics(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, J and dJ/dt from one evaluation of the joint angles' sines and cosines."""
        return model_kinematics(SCARA, self.kernel_parameters, _floats(q), _floats(qd))

    def tool_rotation(self, q: np.ndarray) -> np.ndarray:
        """The tool frame's x axis points along link 2, at angle q1 + q2 from the task frame's x."""
        return model_tool_rotation(SCARA, self.kernel_parameters, _floats(q))

    def inverse_kinematics(self, x: np.ndarray, branch: str) -> np.ndarray:
        """Closed-form inverse kinematics.

        ``branch`` "up" puts the elbow above the line from the base to x when the base is on
        the left (q2 < 0: the joints turn counterclockwise), "down" below it (q2 > 0).
        """
        if branch not in ELBOW_BRANCHES:
            raise ValueError(f"elbow branch must be one of {ELBOW_BRANCHES}, got {branch!r}")
        px, py = np.asarray(x, dtype=float) - self.base
        cos_q2 = (px * px + py * py - self.l1**2 - self.l2**2) / (2.0 * self.l1 * self.l2)
        if not -1.0 <= cos_q2 <= 1.0:
            raise ValueError(f"point {tuple(x)} is out of the robot's reach")
        q2 = math.acos(cos_q2) * (-1.0 if branch == "up" else 1.0)
        q1 = math.atan2(py, px) - math.atan2(self.l2 * math.sin(q2), self.l1 + self.l2 * math.cos(q2))
        return np.array([q1, q2])
