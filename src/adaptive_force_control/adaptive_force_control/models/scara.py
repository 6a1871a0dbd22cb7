"""The direct-drive planar SCARA robot of Section 4, eq. (40)."""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.models.robot_model import RobotModel

ELBOW_BRANCHES = ("up", "down")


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

    def regressor(
        self, q: np.ndarray, qd: np.ndarray, acceleration: np.ndarray, velocity: np.ndarray, gravity: bool = True
    ) -> np.ndarray:
        """Y(q, qd, a, w) of (40) in closed form: the bases above applied to a and w, plus g_i if asked."""
        c2, s2 = math.cos(q[1]), math.sin(q[1])
        qd1, qd2 = float(qd[0]), float(qd[1])
        a1, a2 = float(acceleration[0]), float(acceleration[1])
        w1, w2 = float(velocity[0]), float(velocity[1])
        y = np.array(
            [
                [2.0 * c2 * a1 + c2 * a2 - s2 * (qd2 * w1 + (qd1 + qd2) * w2), a2, a1],
                [c2 * a1 + s2 * qd1 * w1, a1 + a2, 0.0],
            ]
        )
        return y + self.gravity_basis(q).T if gravity else y

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        q12 = q[0] + q[1]
        return self.base + np.array(
            [
                self.l1 * math.cos(q[0]) + self.l2 * math.cos(q12),
                self.l1 * math.sin(q[0]) + self.l2 * math.sin(q12),
            ]
        )

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        q12 = q[0] + q[1]
        s1, c1 = math.sin(q[0]), math.cos(q[0])
        s12, c12 = math.sin(q12), math.cos(q12)
        return np.array(
            [
                [-self.l1 * s1 - self.l2 * s12, -self.l2 * s12],
                [self.l1 * c1 + self.l2 * c12, self.l2 * c12],
            ]
        )

    def jacobian_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        q12 = q[0] + q[1]
        w1, w12 = qd[0], qd[0] + qd[1]
        s1, c1 = math.sin(q[0]), math.cos(q[0])
        s12, c12 = math.sin(q12), math.cos(q12)
        return np.array(
            [
                [-self.l1 * c1 * w1 - self.l2 * c12 * w12, -self.l2 * c12 * w12],
                [-self.l1 * s1 * w1 - self.l2 * s12 * w12, -self.l2 * s12 * w12],
            ]
        )

    def tool_rotation(self, q: np.ndarray) -> np.ndarray:
        """The tool frame's x axis points along link 2, at angle q1 + q2 from the task frame's x."""
        angle = q[0] + q[1]
        c, s = math.cos(angle), math.sin(angle)
        return np.array([[c, -s], [s, c]])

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
