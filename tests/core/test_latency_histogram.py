"""The loop's timing histograms: every sample in the bin its edges say, quantiles bracketing the exact ones."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

from adaptive_force_control.control.latency_histogram import TIMING_BIN_EDGES, LoopTiming, TimingHistogram


def test_the_documented_bins():
    edges = TIMING_BIN_EDGES
    assert edges[0] == 50e-6 and edges[19] == 1e-3 and edges[20] == 1.25e-3
    assert edges[55] == 10e-3 and edges[56] == 12.5e-3 and edges[71] == 50e-3
    assert edges[-4:] == (0.1, 0.2, 0.5, 1.0)
    assert all(b > a for a, b in pairwise(edges))


def test_each_sample_lands_in_the_bin_holding_it():
    rng = np.random.default_rng(3)
    values = np.concatenate([rng.lognormal(np.log(2e-3), 1.0, 5000), [-1e-3, 0.0, 50e-6, 1.0, 3.0]])
    histogram = TimingHistogram()
    for value in values:
        histogram.record(float(value))
    edges = np.array(TIMING_BIN_EDGES)
    lower = np.concatenate([[-np.inf], edges])
    upper = np.concatenate([edges, [np.inf]])
    expected = [int(np.sum((values > lo) & (values <= hi))) for lo, hi in zip(lower, upper, strict=True)]
    assert histogram.counts == expected
    assert histogram.count == values.size and histogram.largest == values.max()


@pytest.mark.parametrize("q", [0.0, 0.01, 0.5, 0.9, 0.99, 0.999, 1.0])
def test_a_quantile_is_the_upper_edge_of_the_bin_holding_the_exact_one(q):
    rng = np.random.default_rng(11)
    values = rng.lognormal(np.log(3e-3), 0.8, 2001)
    histogram = TimingHistogram()
    for value in values:
        histogram.record(float(value))
    exact = float(np.quantile(values, q, method="inverted_cdf"))
    reported = histogram.quantile(q)
    index = int(np.searchsorted(TIMING_BIN_EDGES, exact, side="left"))
    lower = TIMING_BIN_EDGES[index - 1] if index > 0 else -math.inf
    assert lower < exact <= reported
    assert reported == min(TIMING_BIN_EDGES[index] if index < len(TIMING_BIN_EDGES) else math.inf, values.max())


def test_overflow_and_empty():
    histogram = TimingHistogram()
    assert histogram.quantile(0.5) is None and histogram.values("x")["x.max"] is None
    histogram.record(2.5)
    histogram.record(0.0012)
    assert histogram.quantile(1.0) == 2.5 and histogram.quantile(0.5) == 0.00125  # its bin's upper edge
    assert histogram.bins_text() == "1.25:1 >1000:1"


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="NaN"):
        TimingHistogram().record(math.nan)
    with pytest.raises(ValueError, match="strictly increasing"):
        TimingHistogram([1.0, 1.0])
    with pytest.raises(ValueError, match="within"):
        TimingHistogram().quantile(1.5)


def test_loop_timing_records_latency_processing_and_the_period_between_commands():
    timing = LoopTiming()
    for k, latency in enumerate([0.4e-3, 0.6e-3, 0.9e-3]):
        published = 10.0 + 0.005 * k
        timing.record(latency, published - 0.2e-3, published)
    values = timing.values()
    assert values["histogram.latency_s.count"] == 3 and values["histogram.period_s.count"] == 2
    assert values["histogram.processing_s.bins_ms"] == "0.2:3"
    assert values["histogram.latency_s.max"] == 0.9e-3
    assert values["histogram.latency_s.bins_ms"] == "0.4:1 0.6:1 0.9:1"
    assert values["histogram.period_s.p99"] == pytest.approx(0.005)
