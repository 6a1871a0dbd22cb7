"""Rigid constraint surfaces Phi(x) = 0, eq. (2), their task coordinates (4) and friction (3)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from adaptive_force_control.surfaces import surface_kernels


def normal_component(normals: np.ndarray, force: np.ndarray) -> np.ndarray:
    """lambda = (D D^T)^-1 D F: the normal part of (3) for constraint normals D (rows), see surface_kernels."""
    return surface_kernels.normal_component(_floats(normals), _floats(force))


def _floats(values: np.ndarray) -> np.ndarray:
    """``values`` as a float64 array (one kernel signature whatever the caller passes)."""
    return np.asarray(values, dtype=np.float64)


class ConstraintSurface(ABC):
    """m independent rigid hypersurfaces in an n-dimensional task space.

    The task coordinates (4) are r = [r_f; r_p] with r_f = Phi(x) (m entries, zero on the
    surface) and r_p = Psi(x) (n - m motion coordinates along it). The end-effector
    coordinates are x = [p; theta]: the tool point's position p (``position_dimension``
    entries) and tool-orientation coordinates theta (the rest, possibly none).

    Every surface is a kind of surfaces.surface_kernels with its parameters (``kernel_kind``,
    ``kernel_parameters``); the methods below call those compiled kernels.
    """

    #: dimension n of the end-effector coordinates x
    dimension: int
    #: number of entries of x that are the tool point's position (2 planar, 3 spatial)
    position_dimension: int
    #: number of constraints m
    constraint_count: int
    #: the surface's kind for the compiled kernels (surfaces.surface_kernels)
    kernel_kind: int
    #: its float64 parameter array (see surfaces.surface_kernels)
    kernel_parameters: np.ndarray

    @property
    def motion_count(self) -> int:
        """n - m, the number of motion coordinates r_p."""
        return self.dimension - self.constraint_count

    def task_coordinates(self, x: np.ndarray) -> np.ndarray:
        """r(x) = [Phi(x); Psi(x)] of (4), shape (n,)."""
        return self.task_frame(x, np.zeros(self.dimension))[0]

    def task_jacobian(self, x: np.ndarray) -> np.ndarray:
        """J_x = dr/dx = [D; J_xp] of (6), shape (n, n)."""
        return self.task_frame(x, np.zeros(self.dimension))[1]

    def task_jacobian_dot(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """dJ_x/dt along xd, shape (n, n)."""
        return self.task_frame(x, xd)[2]

    def task_frame(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """r, J_x and dJ_x/dt together, from one evaluation."""
        return surface_kernels.surface_task_frame(self.kernel_kind, self.kernel_parameters, _floats(x), _floats(xd))

    def point(self, motion_coordinates: np.ndarray) -> np.ndarray:
        """The point x on the surface (r_f = 0) with r_p = motion_coordinates."""
        return surface_kernels.surface_point(self.kernel_kind, self.kernel_parameters, _floats(motion_coordinates))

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
        stays linear in one mu per constraint. For the semicircle this is eq. (43).
        """
        x = _floats(x)
        if task_jacobian is None:
            task_jacobian = self.task_jacobian(x)
        return surface_kernels.surface_friction_directions(
            self.kernel_kind, self.kernel_parameters, x, _floats(slip), _floats(task_jacobian)
        )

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
    kernel_kind = surface_kernels.SEMICIRCLE

    def __init__(self, radius: float):
        if radius <= 0.0:
            raise ValueError(f"surface radius must be positive, got {radius}")
        self.radius = float(radius)
        self.kernel_parameters = np.array([self.radius])

    def motion_limits(self) -> tuple[np.ndarray, np.ndarray]:
        half = 0.5 * np.pi * self.radius
        return np.array([-half]), np.array([half])
