"""Summary figures of a series of measurements (latencies, periods, skews), for reports and diagnostics."""

from __future__ import annotations

import numpy as np


def spread(values: np.ndarray) -> dict[str, float | None]:
    """Median, 99th percentile and maximum of a series of figures (None each when it is empty)."""
    if values.size == 0:
        return {"median": None, "p99": None, "max": None}
    return {
        "median": float(np.median(values)),
        "p99": float(np.percentile(values, 99)),
        "max": float(np.max(values)),
    }
