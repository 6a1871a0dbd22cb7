"""Inverse, solve and smallest singular value for the tiny matrices of this problem.

For n <= 2 the closed forms are several times cheaper than numpy.linalg's general
routines, whose call overhead dominates at this size; larger matrices go to numpy.
"""

from __future__ import annotations

import math

import numpy as np


def inverse(a: np.ndarray) -> np.ndarray:
    """a^-1; raises numpy.linalg.LinAlgError when a is singular."""
    n = a.shape[0]
    if n == 1:
        if a[0, 0] == 0.0:
            raise np.linalg.LinAlgError("singular 1x1 matrix")
        return 1.0 / a
    if n == 2:
        a00, a01, a10, a11 = a.ravel().tolist()
        det = a00 * a11 - a01 * a10
        if det == 0.0:
            raise np.linalg.LinAlgError("singular 2x2 matrix")
        d = 1.0 / det
        return np.array([[a11 * d, -a01 * d], [-a10 * d, a00 * d]])
    return np.linalg.inv(a)


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b (b a vector or a matrix of columns)."""
    if a.shape[0] == 1:
        if a[0, 0] == 0.0:
            raise np.linalg.LinAlgError("singular 1x1 matrix")
        return b / a[0, 0]
    if a.shape[0] == 2:
        return inverse(a) @ b
    return np.linalg.solve(a, b)


def smallest_singular_value(a: np.ndarray) -> float:
    """sigma_min(a)."""
    n = a.shape[0]
    if n == 1:
        return abs(float(a[0, 0]))
    if n == 2:
        a00, a01, a10, a11 = a.ravel().tolist()
        frobenius2 = a00 * a00 + a01 * a01 + a10 * a10 + a11 * a11
        det = a00 * a11 - a01 * a10
        root = math.sqrt(max(frobenius2 * frobenius2 - 4.0 * det * det, 0.0))
        return math.sqrt(max(0.5 * (frobenius2 - root), 0.0))
    return float(np.linalg.svd(a, compute_uv=False)[-1])


def conditioned_inverse(a: np.ndarray, min_singular_value: float) -> tuple[np.ndarray | None, float]:
    """(a^-1, s) when sigma_min(a) >= min_singular_value, else (None, sigma_min(a)).

    s is sigma_min(a) itself, or for n > 2 a lower bound of it that already clears the
    threshold: 1 / ||a^-1||_F (the Frobenius norm of a^-1 bounds its spectral norm, which
    is 1 / sigma_min), so the SVD is computed only near the threshold.
    """
    if a.shape[0] > 2:
        try:
            inv = np.linalg.inv(a)
        except np.linalg.LinAlgError:
            return None, smallest_singular_value(a)
        bound = 1.0 / math.sqrt(float(np.vdot(inv, inv)))
        if bound >= min_singular_value:
            return inv, bound
        smallest = smallest_singular_value(a)
        return (inv if smallest >= min_singular_value else None), smallest
    smallest = smallest_singular_value(a)
    if smallest < min_singular_value:
        return None, smallest
    return inverse(a), smallest
