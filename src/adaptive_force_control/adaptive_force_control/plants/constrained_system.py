"""The constrained dynamics of (1) with the contact force at one state, solved for any generalized force."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive_force_control import small_linalg


@dataclass(slots=True)
class ConstrainedSystem:
    """M qdd + A lambda = f, G qdd = c at one state, for any f: by the Schur complement S = G M^-1 A,
    lambda = S^-1 (G M^-1 f - c), then qdd = M^-1 f - M^-1 A lambda."""

    inertia_inverse: np.ndarray  # M^-1
    inverse_columns: np.ndarray  # M^-1 A
    rows: np.ndarray  # G
    schur_inverse: np.ndarray  # (G M^-1 A)^-1
    row_acceleration: np.ndarray  # c

    @classmethod
    def of(
        cls, inertia_inverse: np.ndarray, columns: np.ndarray, rows: np.ndarray, row_acceleration: np.ndarray
    ) -> ConstrainedSystem:
        inverse_columns = inertia_inverse @ columns
        schur_inverse = small_linalg.inverse(rows @ inverse_columns)
        return cls(inertia_inverse, inverse_columns, rows, schur_inverse, row_acceleration)

    def solve(self, generalized_force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """qdd and lambda under f = ``generalized_force``."""
        free_acceleration = self.inertia_inverse @ generalized_force
        multipliers = self.schur_inverse @ (self.rows @ free_acceleration - self.row_acceleration)
        return free_acceleration - self.inverse_columns @ multipliers, multipliers


@dataclass(slots=True)
class StageDynamics:
    """What (1) with the sliding contact needs at one state, apart from the torque (see _solve)."""

    q: np.ndarray  # the state it was evaluated at (compared by identity)
    qd: np.ndarray
    slip: np.ndarray
    bias: np.ndarray  # C(q, qd) qd + g(q)
    jacobian: np.ndarray  # J(q)
    normals: np.ndarray  # D, the constraint rows of J_x
    friction: np.ndarray | float  # W diag(mu), zero without friction
    force_directions: np.ndarray  # D^T + W diag(mu)
    system: ConstrainedSystem  # with A = J^T (D^T + W diag(mu)), G = D J

    def with_friction_sign(self, friction_sign: np.ndarray) -> StageDynamics:
        """The same state with the friction columns multiplied by ``friction_sign``."""
        force_directions = self.normals.T + self.friction * friction_sign
        system = self.system
        flipped = ConstrainedSystem.of(
            system.inertia_inverse, self.jacobian.T @ force_directions, system.rows, system.row_acceleration
        )
        return StageDynamics(
            self.q, self.qd, self.slip, self.bias, self.jacobian, self.normals, self.friction, force_directions, flipped
        )
