"""The reference as a trajectory over a horizon: knots exact, quintic motion, linear force."""

import math

import numpy as np
import pytest

from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.trajectories.reference_trajectory import (
    NS,
    ReferenceBuffer,
    SampledTrajectory,
    TrajectoryError,
    quintic_hermite,
    sample_on_grid,
)
from support.paths import ROOT

PERIOD_NS = 5_000_000
BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"


@pytest.fixture(scope="module")
def paper_trajectory():
    return build_trajectory(load_scenario(BASELINE).trajectory)


def test_quintic_meets_both_knots_and_its_derivatives_are_consistent():
    rng = np.random.default_rng(0)
    for _ in range(50):
        p, v, a = (rng.normal(size=(2, 3)) for _ in range(3))
        h = rng.uniform(1e-3, 0.1)
        end = quintic_hermite(p, v, a, h, h)
        for got, want in zip(end, (p[1], v[1], a[1]), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
        tau, d = rng.uniform(0.1, 0.9) * h, 1e-6 * h
        ahead, behind = quintic_hermite(p, v, a, h, tau + d), quintic_hermite(p, v, a, h, tau - d)
        _, velocity, acceleration = quintic_hermite(p, v, a, h, tau)
        np.testing.assert_allclose((ahead[0] - behind[0]) / (2 * d), velocity, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose((ahead[1] - behind[1]) / (2 * d), acceleration, rtol=1e-5, atol=1e-5)


def test_knots_give_the_analytic_reference_bit_for_bit(paper_trajectory):
    """What keeps lockstep equal to in-process: sample j of either is trajectory.at(j T)."""
    chunk = sample_on_grid(paper_trajectory.at, 0, PERIOD_NS, 100, 201)
    for j in range(100, 301):
        got, want = chunk.sample(j * PERIOD_NS), paper_trajectory.at(j * 0.005)
        for name in ("motion", "motion_velocity", "motion_acceleration", "normal_force"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))


def test_knots_taken_from_the_previous_chunk_equal_knots_evaluated_again(paper_trajectory):
    """A horizon overlapping the last one reuses its knots: bit for bit what evaluation gives."""
    previous = sample_on_grid(paper_trajectory.at, 7 * NS, PERIOD_NS, 100, 201)
    for first, count in ((200, 201), (300, 1), (250, 20), (301, 50), (90, 30)):
        reused = sample_on_grid(paper_trajectory.at, 7 * NS, PERIOD_NS, first, count, previous)
        fresh = sample_on_grid(paper_trajectory.at, 7 * NS, PERIOD_NS, first, count)
        assert reused.times_ns == fresh.times_ns
        for name in ("motion", "motion_velocity", "motion_acceleration", "normal_force"):
            np.testing.assert_array_equal(getattr(reused, name), getattr(fresh, name))
    other_grid = sample_on_grid(paper_trajectory.at, 8 * NS, PERIOD_NS, 200, 201, previous)
    np.testing.assert_array_equal(
        other_grid.motion, sample_on_grid(paper_trajectory.at, 8 * NS, PERIOD_NS, 200, 201).motion
    )


def test_between_knots_motion_is_quintic_accurate_and_force_within_the_linear_bound(paper_trajectory):
    start = 1_700_000_000 * NS  # a wall-clock time base: only offsets from the start matter
    chunk = sample_on_grid(paper_trajectory.at, start, PERIOD_NS, 0, 401)
    h = PERIOD_NS / NS
    force_bound = h**2 / 8 * 5.0 * math.pi**2  # |lambda_d''| <= 5 pi^2 for -15 + 5 cos(pi t)
    worst = np.zeros(4)
    for offset_ns in np.random.default_rng(1).integers(0, 400 * PERIOD_NS, 500):
        got = chunk.sample(start + int(offset_ns))
        want = paper_trajectory.at(int(offset_ns) / NS)
        errors = [
            np.abs(getattr(got, name) - getattr(want, name)).max()
            for name in ("motion", "motion_velocity", "motion_acceleration", "normal_force")
        ]
        worst = np.maximum(worst, errors)
    assert worst[0] < 1e-12 and worst[1] < 1e-10 and worst[2] < 1e-7
    assert worst[3] <= force_bound


def test_outside_the_knots_there_is_no_reference_and_the_newest_covering_trajectory_wins(paper_trajectory):
    early = sample_on_grid(paper_trajectory.at, 0, PERIOD_NS, 0, 100)  # 0 .. 0.495 s
    late = sample_on_grid(lambda t: paper_trajectory.at(t + 1.0), 0, PERIOD_NS, 50, 100)  # 0.25 .. 0.745 s
    assert early.sample(-1) is None and early.sample(100 * PERIOD_NS) is None
    buffer = ReferenceBuffer(keep=2)
    assert buffer.sample(0) is None and buffer.end_ns() is None
    buffer.add(early)
    buffer.add(late)
    assert buffer.end_ns() == 149 * PERIOD_NS
    np.testing.assert_array_equal(buffer.sample(10 * PERIOD_NS).motion, early.sample(10 * PERIOD_NS).motion)
    np.testing.assert_array_equal(buffer.sample(60 * PERIOD_NS).motion, late.sample(60 * PERIOD_NS).motion)
    assert buffer.sample(150 * PERIOD_NS) is None
    buffer.add(late)  # keep=2: the early trajectory is forgotten
    assert buffer.sample(10 * PERIOD_NS) is None


@pytest.mark.parametrize(
    ("times", "motion", "message"),
    [
        ((), np.zeros((0, 1)), "no point"),
        ((0, 0), np.zeros((2, 1)), "increase strictly"),
        ((0, 5), np.zeros((3, 1)), "one row per point"),
        ((0, 5), np.array([[0.0], [np.nan]]), "not finite"),
    ],
)
def test_unusable_trajectories_are_refused_with_the_reason(times, motion, message):
    rows = len(times)
    with pytest.raises(TrajectoryError, match=message):
        SampledTrajectory(0, times, motion, np.zeros((rows, 1)), np.zeros((rows, 1)), np.zeros((rows, 1)))
