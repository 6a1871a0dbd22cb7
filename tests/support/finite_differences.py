"""The finite-difference derivative the tests check analytic Jacobians and rates against."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: step of the central differences: their error is O(step^2) against rounding O(eps / step)
FD_STEP = 1e-6


def central_difference(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, direction: np.ndarray, step: float = FD_STEP
) -> np.ndarray:
    """d/ds f(x + s direction) at s = 0."""
    return (f(x + step * direction) - f(x - step * direction)) / (2.0 * step)
