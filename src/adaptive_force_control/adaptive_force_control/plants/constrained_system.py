"""The constrained dynamics of (1) with the contact force at one state, solved for any generalized force.

M qdd + A lambda = f, G qdd = c at one state: by the Schur complement S = G M^-1 A,
lambda = S^-1 (G M^-1 f - c), then qdd = M^-1 f - M^-1 A lambda.
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.compiled import kernel
from adaptive_force_control.small_linalg import inverse, matmul, matvec


@kernel
def dot(a: np.ndarray, b: np.ndarray) -> float:
    """a . b of two vectors, summed in index order (as small_linalg's products)."""
    total = 0.0
    for i in range(a.shape[0]):
        total += a[i] * b[i]
    return total


@kernel
def constrained_solve(
    inertia_inverse: np.ndarray,
    columns: np.ndarray,
    rows: np.ndarray,
    row_acceleration: np.ndarray,
    generalized_force: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """qdd and lambda of M qdd + A lambda = f, G qdd = c (A = ``columns``, G = ``rows``, c, f), by S = G M^-1 A."""
    inverse_columns = matmul(inertia_inverse, columns)
    schur_inverse = inverse(matmul(rows, inverse_columns))
    free_acceleration = matvec(inertia_inverse, generalized_force)
    multipliers = matvec(schur_inverse, matvec(rows, free_acceleration) - row_acceleration)
    return free_acceleration - matvec(inverse_columns, multipliers), multipliers
