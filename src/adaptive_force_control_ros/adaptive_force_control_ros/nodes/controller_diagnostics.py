"""What the controller node puts on /diagnostics besides the timing rule's report: the estimator's
state, and each value's text."""

from __future__ import annotations

import numpy as np

from adaptive_force_control.control.estimates import EstimatorState


def estimator_values(state: EstimatorState, names: list[str]) -> dict[str, object]:
    """The estimator's state for /diagnostics: law, frozen, each estimate with its bounds and clip count
    (``names``: beta_1 .. beta_k, then mu per constraint)."""
    values: dict[str, object] = {"estimator.law": f"{state.law}, no covariance", "estimator.frozen": state.frozen}
    columns = zip(
        np.concatenate([state.parameter_estimate, state.friction_estimate]),
        np.concatenate([state.parameter_bounds.lower, state.friction_bounds.lower]),
        np.concatenate([state.parameter_bounds.upper, state.friction_bounds.upper]),
        np.concatenate([state.parameter_at_lower, state.friction_at_lower]),
        np.concatenate([state.parameter_at_upper, state.friction_at_upper]),
        np.concatenate([state.parameter_clip_count, state.friction_clip_count]),
        strict=True,
    )
    for name, (value, lower, upper, at_lower, at_upper, clipped) in zip(names, columns, strict=True):
        side = "at lower" if at_lower else "at upper" if at_upper else "inside"
        values[f"estimator.{name}"] = float(value)
        values[f"estimator.{name}.bounds"] = f"[{lower:g}, {upper:g}] ({side})"
        values[f"estimator.{name}.clipped"] = int(clipped)
    return values


def format_value(value: object) -> str:
    """A KeyValue's text: numbers to 6 significant digits, a missing figure as 'none'."""
    if value is None:
        return "none"
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    return str(value)
