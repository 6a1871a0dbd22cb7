"""The constrained dynamics of (1) with the contact force at one state, solved for any generalized force.

M qdd + A lambda = f, G qdd = c at one state: by the Schur complement S = G M^-1 A,
lambda = S^-1 (G M^-1 f - c), then qdd = M^-1 f - M^-1 A lambda. Also the tiny inverse, solve and
smallest singular value the compiled plant uses (closed forms for n <= 2, LAPACK above, as
``small_linalg`` computes them for the interpreted layers).
"""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.compiled import kernel


@kernel
def inverse(a: np.ndarray) -> np.ndarray:
    """a^-1; raises numpy.linalg.LinAlgError when a is singular."""
    n = a.shape[0]
    if n == 1:
        if a[0, 0] == 0.0:
            raise np.linalg.LinAlgError("singular 1x1 matrix")
        return 1.0 / a
    if n == 2:
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        if det == 0.0:
            raise np.linalg.LinAlgError("singular 2x2 matrix")
        d = 1.0 / det
        result = np.empty((2, 2))
        result[0, 0], result[0, 1] = a[1, 1] * d, -a[0, 1] * d
        result[1, 0], result[1, 1] = -a[1, 0] * d, a[0, 0] * d
        return result
    return np.ascontiguousarray(np.linalg.inv(a))


@kernel
def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b (b a vector)."""
    if a.shape[0] == 1:
        if a[0, 0] == 0.0:
            raise np.linalg.LinAlgError("singular 1x1 matrix")
        return b / a[0, 0]
    if a.shape[0] == 2:
        return inverse(a) @ b
    return np.linalg.solve(a, b)


@kernel
def smallest_singular_value(a: np.ndarray) -> float:
    """sigma_min(a)."""
    n = a.shape[0]
    if n == 1:
        return abs(a[0, 0])
    if n == 2:
        a00, a01, a10, a11 = a[0, 0], a[0, 1], a[1, 0], a[1, 1]
        frobenius2 = a00 * a00 + a01 * a01 + a10 * a10 + a11 * a11
        det = a00 * a11 - a01 * a10
        root = math.sqrt(max(frobenius2 * frobenius2 - 4.0 * det * det, 0.0))
        return math.sqrt(max(0.5 * (frobenius2 - root), 0.0))
    return np.linalg.svd(np.ascontiguousarray(a))[1][-1]


@kernel
def constrained_solve(
    inertia_inverse: np.ndarray,
    columns: np.ndarray,
    rows: np.ndarray,
    row_acceleration: np.ndarray,
    generalized_force: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """qdd and lambda of M qdd + A lambda = f, G qdd = c (A = ``columns``, G = ``rows``, c, f), by S = G M^-1 A."""
    inverse_columns = inertia_inverse @ np.ascontiguousarray(columns)
    schur_inverse = inverse(np.ascontiguousarray(rows) @ inverse_columns)
    free_acceleration = inertia_inverse @ generalized_force
    multipliers = schur_inverse @ (np.ascontiguousarray(rows) @ free_acceleration - row_acceleration)
    return free_acceleration - inverse_columns @ multipliers, multipliers
