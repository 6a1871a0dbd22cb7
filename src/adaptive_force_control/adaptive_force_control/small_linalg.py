"""Inverse, solve and smallest singular value for the tiny matrices of this problem, compiled.

For n <= 2 the closed forms are written out; larger matrices go to LAPACK (numpy.linalg, which
numba compiles to the same routines). The small products the kernels need (matrix times
vector, matrix times matrix, transposed products) are written as plain loops here, so that a
compiled and an interpreted run (NUMBA_DISABLE_JIT=1) add the same terms in the same order.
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
        out = np.empty((1, 1))
        out[0, 0] = 1.0 / a[0, 0]
        return out
    if n == 2:
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        if det == 0.0:
            raise np.linalg.LinAlgError("singular 2x2 matrix")
        d = 1.0 / det
        out = np.empty((2, 2))
        out[0, 0] = a[1, 1] * d
        out[0, 1] = -a[0, 1] * d
        out[1, 0] = -a[1, 0] * d
        out[1, 1] = a[0, 0] * d
        return out
    return np.linalg.inv(np.ascontiguousarray(a))


@kernel
def matvec(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """a v."""
    out = np.zeros(a.shape[0])
    for i in range(a.shape[0]):
        total = 0.0
        for j in range(a.shape[1]):
            total += a[i, j] * v[j]
        out[i] = total
    return out


@kernel
def matvec_transposed(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """a^T v."""
    out = np.zeros(a.shape[1])
    for j in range(a.shape[1]):
        total = 0.0
        for i in range(a.shape[0]):
            total += a[i, j] * v[i]
        out[j] = total
    return out


@kernel
def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a b."""
    out = np.zeros((a.shape[0], b.shape[1]))
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            total = 0.0
            for p in range(a.shape[1]):
                total += a[i, p] * b[p, j]
            out[i, j] = total
    return out


@kernel
def matmul_transposed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a^T b."""
    out = np.zeros((a.shape[1], b.shape[1]))
    for i in range(a.shape[1]):
        for j in range(b.shape[1]):
            total = 0.0
            for p in range(a.shape[0]):
                total += a[p, i] * b[p, j]
            out[i, j] = total
    return out


@kernel
def solve_vector(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b for a vector b."""
    if a.shape[0] <= 2:
        return matvec(inverse(a), b)
    return np.linalg.solve(np.ascontiguousarray(a), np.ascontiguousarray(b))


@kernel
def solve_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b for a matrix b of columns."""
    if a.shape[0] <= 2:
        return matmul(inverse(a), b)
    return np.linalg.solve(np.ascontiguousarray(a), np.ascontiguousarray(b))


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b (b a vector or a matrix of columns); raises numpy.linalg.LinAlgError when a is singular."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return solve_vector(a, b) if b.ndim == 1 else solve_matrix(a, b)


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
def conditioned_inverse(a: np.ndarray, min_singular_value: float) -> tuple[np.ndarray, float, bool]:
    """(a^-1, s, True) when sigma_min(a) >= min_singular_value, else (anything, sigma_min(a), False).

    s is sigma_min(a) itself, or for n > 2 a lower bound of it that already clears the
    threshold: 1 / ||a^-1||_F (the Frobenius norm of a^-1 bounds its spectral norm, which
    is 1 / sigma_min), so the SVD is computed only near the threshold.
    """
    n = a.shape[0]
    if n > 2:
        try:
            inv = np.linalg.inv(np.ascontiguousarray(a))
        except Exception:
            return np.zeros((n, n)), smallest_singular_value(a), False
        bound = 1.0 / math.sqrt(np.sum(inv * inv))
        if bound >= min_singular_value:
            return inv, bound, True
        smallest = smallest_singular_value(a)
        return inv, smallest, smallest >= min_singular_value
    smallest = smallest_singular_value(a)
    if smallest < min_singular_value:
        return np.zeros((n, n)), smallest, False
    return inverse(a), smallest, True
