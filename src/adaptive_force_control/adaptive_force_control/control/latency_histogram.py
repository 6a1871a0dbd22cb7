"""Fixed-bin histograms of the loop's timing (state stamp -> command latency, state received -> command
published, command period), kept over the whole run: recording a sample is a bisection and two
increments, so the loop can afford a few per step.

The bins (TIMING_BIN_EDGES, upper edges in seconds; a bin holds the values in (previous edge, edge]):
50 µs wide up to 1 ms, 250 µs wide up to 10 ms, 2.5 ms wide up to 50 ms, then 100 ms, 200 ms, 500 ms
and 1 s, and one overflow bin above 1 s. The first bin also holds every value at or below 50 µs,
negative ones included (a stamp ahead of the node's clock). A quantile is reported as the upper edge
of the bin the sample of that rank falls in (never above the largest value seen): the true quantile
lies in that bin, so the figure is an upper bound at most one bin width above it.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections.abc import Sequence
from itertools import pairwise

TIMING_BIN_EDGES: tuple[float, ...] = (
    *(round(k * 50e-6, 9) for k in range(1, 21)),
    *(round(1e-3 + k * 250e-6, 9) for k in range(1, 37)),
    *(round(10e-3 + k * 2.5e-3, 9) for k in range(1, 17)),
    0.1,
    0.2,
    0.5,
    1.0,
)


class TimingHistogram:
    """Counts of a series of durations (s) in fixed bins, with the count and the largest value."""

    def __init__(self, edges: Sequence[float] = TIMING_BIN_EDGES):
        if not edges or any(not math.isfinite(e) for e in edges) or any(b <= a for a, b in pairwise(edges)):
            raise ValueError(f"histogram bin edges must be finite and strictly increasing, got {list(edges)}")
        self.edges = list(edges)
        #: counts[i]: values in (edges[i - 1], edges[i]]; counts[-1]: values above edges[-1]
        self.counts = [0] * (len(self.edges) + 1)
        self.count = 0
        self.largest = -math.inf

    def record(self, value: float) -> None:
        """One sample (a NaN is refused: it would fall in no bin)."""
        if value != value:
            raise ValueError("a timing histogram cannot record NaN")
        self.counts[bisect_left(self.edges, value)] += 1
        self.count += 1
        if value > self.largest:
            self.largest = value

    def quantile(self, q: float) -> float | None:
        """The upper edge of the bin holding the sample of rank ceil(q * count) (the largest value when
        that is smaller, or for the overflow bin); None before the first sample."""
        if not 0.0 <= q <= 1.0:
            raise ValueError(f"a quantile is within [0, 1], got {q}")
        if self.count == 0:
            return None
        rank = max(1, math.ceil(q * self.count))
        seen = 0
        for index, n in enumerate(self.counts):
            seen += n
            if seen >= rank:
                return self.largest if index == len(self.edges) else min(self.edges[index], self.largest)
        raise AssertionError("the counts add up to the count")

    def bins_text(self) -> str:
        """The non-empty bins, as 'edge:count' with edges in ms ('>1000:n' for the overflow bin)."""
        parts = [f"{edge * 1e3:g}:{n}" for edge, n in zip(self.edges, self.counts[:-1], strict=True) if n]
        if self.counts[-1]:
            parts.append(f">{self.edges[-1] * 1e3:g}:{self.counts[-1]}")
        return " ".join(parts)

    def values(self, name: str) -> dict[str, object]:
        """``name``.count, .p50, .p99, .max (s) and .bins_ms (bins_text) for /diagnostics."""
        return {
            f"{name}.count": self.count,
            f"{name}.p50": self.quantile(0.5),
            f"{name}.p99": self.quantile(0.99),
            f"{name}.max": self.largest if self.count else None,
            f"{name}.bins_ms": self.bins_text(),
        }


class LoopTiming:
    """The loop's histograms: state stamp -> command latency, state received -> command published (the
    node's own share of it), and the period between computed commands."""

    def __init__(self) -> None:
        self.latency = TimingHistogram()
        self.processing = TimingHistogram()
        self.period = TimingHistogram()
        self.last_command_s: float | None = None

    def record(self, latency_s: float, received_s: float, published_s: float) -> None:
        """A computed command: its latency, its processing time and (from the second on) the interval since
        the previous one (``received_s``, ``published_s`` on one monotonic clock)."""
        self.latency.record(latency_s)
        self.processing.record(published_s - received_s)
        if self.last_command_s is not None:
            self.period.record(published_s - self.last_command_s)
        self.last_command_s = published_s

    def values(self) -> dict[str, object]:
        return {
            **self.latency.values("histogram.latency_s"),
            **self.processing.values("histogram.processing_s"),
            **self.period.values("histogram.period_s"),
        }
