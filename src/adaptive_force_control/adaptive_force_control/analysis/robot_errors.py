"""Tracking errors of a run on a spatial task: force, path (the contact point's in-surface error),
orientation, and the final friction estimate; the figures issue 9's checks and tables use."""

from __future__ import annotations

import numpy as np


def tracking_errors(series: dict[str, np.ndarray], settle_time: float, path_coordinates: int = 2) -> dict[str, float]:
    """rms e_f, mean |lambda|, rms path error (the first ``path_coordinates`` motion coordinates, m),
    rms orientation error (the rest, rad), and the largest |e_f|, over t >= ``settle_time``."""
    after = series["time"] >= settle_time
    force_error = series["force_error"][after]
    motion_error = series["motion_error"][after]
    path = motion_error[:, :path_coordinates]
    orientation = motion_error[:, path_coordinates:]
    return {
        "rms_force_error": float(np.sqrt(np.mean(np.sum(force_error**2, axis=1)))),
        "max_force_error": float(np.max(np.abs(force_error))),
        "mean_normal_force": float(np.mean(np.abs(series["normal_force"][after]))),
        "rms_path_error": float(np.sqrt(np.mean(np.sum(path**2, axis=1)))),
        "rms_orientation_error": float(np.sqrt(np.mean(np.sum(orientation**2, axis=1)))) if orientation.size else 0.0,
        "final_friction_estimate": float(series["friction_estimate"][-1][0]),
    }
