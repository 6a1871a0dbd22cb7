"""Rigid constraint surfaces Phi(x) = 0, eq. (2), their task coordinates (4) and friction (3)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from adaptive_force_control import small_linalg


def normal_component(normals: np.ndarray, force: np.ndarray) -> np.ndarray:
    """lambda = (D D^T)^-1 D F: the normal part of (3) for constraint normals D (rows).

    The friction part of (3) is tangent to the surface (D F_t = 0), so it drops out.
    """
    return small_linalg.solve(normals @ normals.T, normals @ force)


class ConstraintSurface(ABC):
    """m independent rigid hypersurfaces in an n-dimensional task space.

    The task coordinates (4) are r = [r_f; r_p] with r_f = Phi(x) (m entries, zero on the
    surface) and r_p = Psi(x) (n - m motion coordinates along it). The end-effector
    coordinates are x = [p; theta]: the tool point's position p (``position_dimension``
    entries) and tool-orientation coordinates theta (the rest, possibly none).
    """

    #: dimension n of the end-effector coordinates x
    dimension: int
    #: number of entries of x that are the tool point's position (2 planar, 3 spatial)
    position_dimension: int
    #: number of constraints m
    constraint_count: int

    @property
    def motion_count(self) -> int:
        """n - m, the number of motion coordinates r_p."""
        return self.dimension - self.constraint_count

    @abstractmethod
    def task_coordinates(self, x: np.ndarray) -> np.ndarray:
        """r(x) = [Phi(x); Psi(x)] of (4), shape (n,)."""

    @abstractmethod
    def task_jacobian(self, x: np.ndarray) -> np.ndarray:
        """J_x = dr/dx = [D; J_xp] of (6), shape (n, n)."""

    @abstractmethod
    def task_jacobian_dot(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """dJ_x/dt along xd, shape (n, n)."""

    def task_frame(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """r, J_x and dJ_x/dt together (a surface may share one evaluation among them)."""
        return self.task_coordinates(x), self.task_jacobian(x), self.task_jacobian_dot(x, xd)

    @abstractmethod
    def point(self, motion_coordinates: np.ndarray) -> np.ndarray:
        """The point x on the surface (r_f = 0) with r_p = motion_coordinates."""

    @abstractmethod
    def motion_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of r_p over which the surface exists."""

    def friction_directions(
        self, x: np.ndarray, slip: np.ndarray, task_jacobian: np.ndarray | None = None
    ) -> np.ndarray:
        """W(x, slip), shape (n, m), with the friction force of (3) F_t = W diag(mu) lambda.

        ``task_jacobian``: J_x(x), if the caller has it already.

        ``slip`` is the sliding direction in motion coordinates (a unit vector, or zero
        when the end effector does not slide). Coulomb friction on the environment acts
        along the contact point's velocity with magnitude mu_i |lambda_i|. As in (3) this is
        written linear in lambda for pressing contact (lambda < 0, so |lambda| = -lambda):
        each column is minus the unit Cartesian sliding direction of the contact point, the
        position part of J_x^-1 [0; slip], with zero orientation rows. W is zero when the
        end effector does not slide, or only turns (the position part vanishes: exactly, since
        r_f and the position motion coordinates do not depend on theta), so Y_mu of (16)
        stays linear in one mu per constraint.
        """
        slip = np.asarray(slip, dtype=float)
        directions = np.zeros((self.dimension, self.constraint_count))
        if not slip.any():
            return directions
        m = self.constraint_count
        if task_jacobian is None:
            task_jacobian = self.task_jacobian(x)
        velocity_direction = small_linalg.solve(task_jacobian, np.concatenate([np.zeros(m), slip]))
        sliding = velocity_direction[: self.position_dimension]
        sliding_speed = float(np.linalg.norm(sliding))
        if sliding_speed == 0.0:
            return directions
        directions[: self.position_dimension] = -(sliding / sliding_speed)[:, None]
        return directions

    def normal_force(self, x: np.ndarray, force: np.ndarray) -> np.ndarray:
        """lambda from a Cartesian contact force F at x (see normal_component)."""
        return normal_component(self.task_jacobian(x)[: self.constraint_count], force)


class Semicircle(ConstraintSurface):
    """The semicircle of Section 4, eqs. (41)-(43), centred on the task-frame origin.

    r_f = sqrt(x^2 + y^2) - R and r_p = R theta with theta = atan2(x, y), so theta = 0 at
    the top of the circle and r_p grows clockwise; r_f and r_p are orthogonal.
    """

    dimension = 2
    position_dimension = 2
    constraint_count = 1

    def __init__(self, radius: float):
        if radius <= 0.0:
            raise ValueError(f"surface radius must be positive, got {radius}")
        self.radius = float(radius)

    def task_coordinates(self, x: np.ndarray) -> np.ndarray:
        px, py = x.tolist()
        return np.array([math.hypot(px, py) - self.radius, self.radius * math.atan2(px, py)])

    def task_jacobian(self, x: np.ndarray) -> np.ndarray:
        return self._jacobian(*x.tolist())

    def task_jacobian_dot(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        return self._jacobian_dot(*x.tolist(), *xd.tolist())

    def task_frame(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        px, py = x.tolist()
        vx, vy = xd.tolist()
        return self.task_coordinates(x), self._jacobian(px, py), self._jacobian_dot(px, py, vx, vy)

    def _jacobian(self, px: float, py: float) -> np.ndarray:
        rho2 = px * px + py * py
        rho = math.sqrt(rho2)
        k = self.radius / rho2
        return np.array([[px / rho, py / rho], [k * py, -k * px]])

    def _jacobian_dot(self, px: float, py: float, vx: float, vy: float) -> np.ndarray:
        rho2 = px * px + py * py
        rho = math.sqrt(rho2)
        rho_dot = (px * vx + py * vy) / rho
        k = self.radius / rho2
        k_dot = -2.0 * self.radius * (px * vx + py * vy) / (rho2 * rho2)
        return np.array(
            [
                [vx / rho - px * rho_dot / rho2, vy / rho - py * rho_dot / rho2],
                [k_dot * py + k * vy, -k_dot * px - k * vx],
            ]
        )

    def point(self, motion_coordinates: np.ndarray) -> np.ndarray:
        theta = float(motion_coordinates[0]) / self.radius
        return self.radius * np.array([np.sin(theta), np.cos(theta)])

    def motion_limits(self) -> tuple[np.ndarray, np.ndarray]:
        half = 0.5 * np.pi * self.radius
        return np.array([-half]), np.array([half])

    def friction_directions(
        self, x: np.ndarray, slip: np.ndarray, task_jacobian: np.ndarray | None = None
    ) -> np.ndarray:
        """Eq. (43): F_t = -[cos theta; -sin theta] mu sgn(rd_p) f_n, theta = atan2(x, y)."""
        px, py = x.tolist()
        scale = -float(slip[0]) / math.hypot(px, py)
        return np.array([[py * scale], [-px * scale]])
