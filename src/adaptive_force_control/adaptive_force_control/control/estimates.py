"""Guarded adaptation: the boxes beta_hat and mu_hat are projected onto after each step of (23)-(24),
the projection itself, and the estimator's state as /diagnostics reports it."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from adaptive_force_control.compiled import kernel


@dataclass(frozen=True)
class EstimateBounds:
    """The box [lower, upper] onto which an estimate is projected after each step of (23) or (24)."""

    lower: np.ndarray
    upper: np.ndarray

    @cached_property
    def confines(self) -> bool:
        """False when every bound is infinite: projecting onto the box then never moves an estimate."""
        return bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any())


def bounds_or_unbounded(bounds: EstimateBounds | None, size: int) -> EstimateBounds:
    """``bounds`` as float arrays, or the unbounded box (every bound infinite) when there are none."""
    if bounds is None:
        return EstimateBounds(np.full(size, -np.inf), np.full(size, np.inf))
    return EstimateBounds(np.array(bounds.lower, dtype=float), np.array(bounds.upper, dtype=float))


#: the adaptation law: the paper's gradient law, which propagates no covariance
ESTIMATOR_LAW = "gradient (23)-(24)"


@dataclass(frozen=True)
class EstimatorState:
    """The estimator at the current sample boundary, for /diagnostics.

    Bounds are -inf / inf where none is configured; "at a bound" and the clip counts cover
    adapted components only (beta_E, and mu_hat when friction_compensation = estimated).
    """

    law: str  # ESTIMATOR_LAW: no covariance, the state is the estimates themselves
    parameter_estimate: np.ndarray  # beta_hat now; the next sample first adds the pending Euler step, if any
    friction_estimate: np.ndarray  # mu_hat
    estimated_parameters: np.ndarray  # beta_E mask; the others (beta_R) are never adapted or projected
    friction_estimated: bool  # mu_hat adapted by (24)
    parameter_bounds: EstimateBounds
    friction_bounds: EstimateBounds
    parameter_at_lower: np.ndarray  # adapted beta_hat components sitting on their lower bound
    parameter_at_upper: np.ndarray
    friction_at_lower: np.ndarray
    friction_at_upper: np.ndarray
    parameter_clip_count: np.ndarray  # Euler steps at which the projection moved each beta_hat component
    friction_clip_count: np.ndarray  # the same for mu_hat
    adaptation: bool  # configured: false is the non-adaptive law (estimates held from the start)
    frozen: bool  # held at run time by freeze_adaptation


@kernel
def project_in_place(
    estimate: np.ndarray, lower: np.ndarray, upper: np.ndarray, adapted: np.ndarray, moves: np.ndarray
) -> int:
    """The projection of project_onto_bounds in place: the adapted components (``adapted`` nonzero)
    outside [lower, upper] are set to the nearer bound, and ``moves`` counts one for each of them.
    Returns how many it moved (a result, so that the kernels' library can export it: it holds no
    function without one, and a run-time change of the bounds then loaded numba in the loop)."""
    moved = 0
    for i in range(estimate.shape[0]):
        if adapted[i] != 0 and estimate[i] < lower[i]:
            estimate[i] = lower[i]
            moves[i] += 1
            moved += 1
        elif adapted[i] != 0 and estimate[i] > upper[i]:
            estimate[i] = upper[i]
            moves[i] += 1
            moved += 1
    return moved


def warm_up() -> None:
    """Load (or compile) the projection now: a run-time change of the bounds projects the estimates at once,
    and its first call loaded numba there, in the loop (0.6-0.9 s, and the robot lost its contact)."""
    one = np.ones(1)
    project_onto_bounds(one, EstimateBounds(-one, one), one)


def project_onto_bounds(
    estimate: np.ndarray, bounds: EstimateBounds, adapted: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Gamma^-1-weighted projection of an Euler step of (23)-(24) onto the box, and which components it moved.

    With diagonal Gamma the weighted distance sum_i (x_i - y_i)^2 / gamma_i separates by
    component, so the box's nearest point is the componentwise clip, whatever the gains.
    Components not adapted are returned untouched.
    """
    projected = np.array(estimate, dtype=np.float64)
    moves = np.zeros(len(projected), dtype=np.int64)
    lower, upper = np.asarray(bounds.lower, dtype=np.float64), np.asarray(bounds.upper, dtype=np.float64)
    project_in_place(projected, lower, upper, np.asarray(adapted, dtype=np.float64), moves)
    return projected, moves > 0
