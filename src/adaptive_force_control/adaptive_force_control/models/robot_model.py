"""Rigid-link robot models, eq. (1), written linear in the parameter vector beta (Property 3).

A model supplies, for each parameter beta_i, the matrices that multiply it:

    M(q) = sum_i beta_i M_i(q),  C(q, qd) = sum_i beta_i C_i(q, qd),  g(q) = sum_i beta_i g_i(q)

so that every quantity built from them (the task-space matrices, the regressors
Y_beta of (15)) is linear in beta by construction, and one set of formulas serves
both the true plant and the controller's estimates.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

#: the inverse kinematics' branches of a two-link arm (and the seeds of a URDF arm's elbow)
ELBOW_BRANCHES = ("up", "down")


class RobotModel(ABC):
    """An n-joint rigid robot, eq. (1), with k inertia parameters beta (Property 3)."""

    #: number of joints n
    dof: int
    #: number of parameters k
    parameter_count: int
    #: physical meaning of each beta_i, for logs and messages
    parameter_names: tuple[str, ...]
    #: x = [tool point position (this many entries, 2 planar or 3 spatial); tool orientation coordinates]
    position_dimension: int
    #: the model's kind for the compiled kernels (models.model_kernels), None when it has none
    #: (a URDF arm: pinocchio computes its terms; such a model's Python methods are its implementation)
    kernel_kind: int | None = None
    #: the float64 parameter array the kernels take with kernel_kind (empty without a kind)
    kernel_parameters: np.ndarray = np.zeros(0)

    @abstractmethod
    def inertia_basis(self, q: np.ndarray) -> np.ndarray:
        """M_i(q) for every parameter, shape (k, n, n)."""

    @abstractmethod
    def coriolis_basis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C_i(q, qd) for every parameter, shape (k, n, n); sum beta_i C_i gives C of (1)."""

    @abstractmethod
    def gravity_basis(self, q: np.ndarray) -> np.ndarray:
        """g_i(q) for every parameter, shape (k, n)."""

    @abstractmethod
    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """End-effector coordinates x(q), shape (n,)."""

    @abstractmethod
    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J(q) = dx/dq, shape (n, n)."""

    @abstractmethod
    def jacobian_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """dJ/dt along qd, shape (n, n)."""

    def kinematics(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x(q), J(q) and dJ/dt along qd together (a model may share one evaluation among them)."""
        return self.forward_kinematics(q), self.jacobian(q), self.jacobian_dot(q, qd)

    @abstractmethod
    def tool_rotation(self, q: np.ndarray) -> np.ndarray:
        """Orientation of the tool (wrist-sensor) frame in the task frame, shape (n, n).

        A vector v_tool measured in the tool frame is rotation @ v_tool in the task frame.
        """

    @abstractmethod
    def inverse_kinematics(self, x: np.ndarray, branch: str) -> np.ndarray:
        """Joint angles reaching x on the named branch; raises ValueError when out of reach."""

    def regressor(
        self, q: np.ndarray, qd: np.ndarray, acceleration: np.ndarray, velocity: np.ndarray, gravity: bool = True
    ) -> np.ndarray:
        """Y(q, qd, a, w), shape (n, k), with Y beta = M(q) a + C(q, qd) w + g(q) of (1) (Property 3).

        Without ``gravity`` the g(q) part is left out. Every regressor of (15) is this one with
        a and w built from the task-space signals (see task_space.parameter_regressor).
        """
        y = self.inertia_basis(q) @ acceleration + self.coriolis_basis(q, qd) @ velocity
        if gravity:
            y = y + self.gravity_basis(q)
        return y.T

    def bias_forces(self, q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + g(q) of (1) for parameters beta."""
        return self.coriolis(q, qd, beta) @ qd + self.gravity(q, beta)

    def inertia(self, q: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """M(q) of (1) for parameters beta."""
        basis = self.inertia_basis(q)
        return (beta @ basis.reshape(len(beta), -1)).reshape(basis.shape[1:])

    def coriolis(self, q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """C(q, qd) of (1) for parameters beta."""
        basis = self.coriolis_basis(q, qd)
        return (beta @ basis.reshape(len(beta), -1)).reshape(basis.shape[1:])

    def gravity(self, q: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """g(q) of (1) for parameters beta."""
        return beta @ self.gravity_basis(q)
