"""One row of a sweep's table: a cell's parameters, how its run ended and its metrics."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

#: how a cell ended: ran to the end below the divergence threshold, diverged (threshold or an
#: early stop of the plant), raised, or was not run (the sweep was interrupted first)
STABLE, DIVERGED, FAILED, NOT_RUN = "stable", "diverged", "failed", "not run"

#: the scalar figures a map can show: compute_metrics' errors and divergence time, the cell's wall time
METRICS = (
    "rms_e_f",
    "max_e_f",
    "rms_e_p",
    "max_e_p",
    "rms_e_f_after_2s",
    "max_e_f_after_2s",
    "rms_e_p_after_2s",
    "max_e_p_after_2s",
    "divergence_time",
    "wall_time",
)


@dataclass(frozen=True)
class SweepRow:
    """A cell's outcome; ``metrics`` is exactly compute_metrics' dictionary of its run (empty if none)."""

    index: int
    name: str
    parameters: dict[str, Any]
    status: str
    termination: str = ""
    message: str = ""
    wall_time: float | None = None
    metrics: dict[str, Any] = field(default_factory=dict)

    def value(self, metric: str) -> float | None:
        """A metric of METRICS (None where the cell has none)."""
        return self.wall_time if metric == "wall_time" else self.metrics.get(metric)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def status_counts(rows: list[SweepRow]) -> dict[str, int]:
    """How many rows have each status, in order of first appearance."""
    counts: dict[str, int] = {}
    for row in rows:
        counts[row.status] = counts.get(row.status, 0) + 1
    return counts
