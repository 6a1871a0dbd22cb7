"""Error metrics of one run, from its time series alone (in-process or from a bag)."""

from __future__ import annotations

from typing import Any

import numpy as np

#: metrics over t >= this (s) carry the suffix _after_2s
LATE_WINDOW_START = 2.0


def _rms(values: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(values**2))) if values.size else None


def _max(values: np.ndarray) -> float | None:
    return float(np.max(np.abs(values))) if values.size else None


def error_metrics(time: np.ndarray, motion_error: np.ndarray, force_error: np.ndarray) -> dict[str, float | None]:
    """rms/max of |e_p| and |e_f| over the run and over t >= 2 s (force: without the sample at t = 0,
    whose error is only the initial condition)."""
    motion = np.linalg.norm(motion_error.reshape(len(time), -1), axis=1)
    force = np.linalg.norm(force_error.reshape(len(time), -1), axis=1)
    after = time >= LATE_WINDOW_START - 1e-9
    force_samples = time > 0.0
    return {
        "rms_e_p": _rms(motion),
        "max_e_p": _max(motion),
        "rms_e_f": _rms(force[force_samples]),
        "max_e_f": _max(force[force_samples]),
        "rms_e_p_after_2s": _rms(motion[after]),
        "max_e_p_after_2s": _max(motion[after]),
        "rms_e_f_after_2s": _rms(force[after & force_samples]),
        "max_e_f_after_2s": _max(force[after & force_samples]),
    }


def compute_metrics(
    series: dict[str, np.ndarray],
    divergence_threshold: float = 50.0,
    fault_time: float | None = None,
) -> dict[str, Any]:
    """error_metrics of the series, final estimates, divergence.

    A run counts as diverged at the first sample with |e_f| above the threshold (t > 0), or
    when the plant stopped it early (``fault_time``), whichever is first.
    """
    t = series["time"]
    metrics: dict[str, Any] = error_metrics(t, series["motion_error"], series["force_error"])
    metrics["final_beta_hat"] = series["parameter_estimate"][-1].tolist()
    metrics["final_mu_hat"] = series["friction_estimate"][-1].tolist()
    force_error = np.linalg.norm(series["force_error"].reshape(len(t), -1), axis=1)
    over = np.flatnonzero((t > 0.0) & (force_error > divergence_threshold))
    times = [float(t[over[0]])] if over.size else []
    if fault_time is not None:
        times.append(float(fault_time))
    metrics["diverged"] = bool(times)
    metrics["divergence_time"] = min(times) if times else None
    metrics["simulated_time"] = float(t[-1]) if t.size else 0.0
    return metrics


def estimate_errors(
    metrics: dict[str, Any], true_parameters: list[float], true_friction: list[float]
) -> dict[str, list[float]]:
    """The final estimates' errors against the true values, element by element: β̂ − β and μ̂ − μ."""
    errors = {}
    for key, true in (("final_beta_hat", true_parameters), ("final_mu_hat", true_friction)):
        final, true = np.array(metrics[key], dtype=float), np.array(true, dtype=float)
        if final.shape != true.shape:
            raise ValueError(f"{key} has {final.size} elements, the true values {true.size}")
        errors[f"{key}_error"] = (final - true).tolist()
    return errors
