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


def compute_metrics(
    series: dict[str, np.ndarray],
    divergence_threshold: float = 50.0,
    fault_time: float | None = None,
) -> dict[str, Any]:
    """rms/max of e_p and e_f (SI units) over the run and over t >= 2 s, final estimates, divergence.

    Force metrics leave out the sample at t = 0, whose error is only the initial
    condition. A run counts as diverged at the first sample with |e_f| above the
    threshold, or when the plant stopped it early (``fault_time``), whichever is first.
    """
    t = series["time"]
    motion_error = np.linalg.norm(series["motion_error"].reshape(len(t), -1), axis=1)
    force_error = np.linalg.norm(series["force_error"].reshape(len(t), -1), axis=1)
    after = t >= LATE_WINDOW_START - 1e-9
    force_samples = t > 0.0
    metrics: dict[str, Any] = {
        "rms_e_p": _rms(motion_error),
        "max_e_p": _max(motion_error),
        "rms_e_f": _rms(force_error[force_samples]),
        "max_e_f": _max(force_error[force_samples]),
        "rms_e_p_after_2s": _rms(motion_error[after]),
        "max_e_p_after_2s": _max(motion_error[after]),
        "rms_e_f_after_2s": _rms(force_error[after & force_samples]),
        "max_e_f_after_2s": _max(force_error[after & force_samples]),
        "final_beta_hat": series["parameter_estimate"][-1].tolist(),
        "final_mu_hat": series["friction_estimate"][-1].tolist(),
    }
    over = np.flatnonzero(force_samples & (force_error > divergence_threshold))
    times = [float(t[over[0]])] if over.size else []
    if fault_time is not None:
        times.append(float(fault_time))
    metrics["diverged"] = bool(times)
    metrics["divergence_time"] = min(times) if times else None
    metrics["simulated_time"] = float(t[-1]) if t.size else 0.0
    return metrics
