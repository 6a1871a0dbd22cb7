"""Reference trajectories and run metrics against closed forms."""

import math

import numpy as np
import pytest

from adaptive_force_control.analysis.metrics import compute_metrics, estimate_errors
from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.trajectories.trajectory import Harmonics


def test_paper_trajectories():
    trajectory = build_trajectory(load_scenario("config/scenarios/baseline.yaml").trajectory)
    r = 0.2
    for t in np.linspace(0.0, 10.0, 37):
        ref = trajectory.at(t)
        assert ref.motion[0] == pytest.approx(-(r * math.pi / 6) * (1 + math.cos(0.5 * math.pi * t)), abs=1e-15)
        assert ref.normal_force[0] == pytest.approx(-15 + 5 * math.cos(math.pi * t), abs=1e-13)
        assert ref.motion_velocity[0] == pytest.approx(
            (r * math.pi / 6) * 0.5 * math.pi * math.sin(0.5 * math.pi * t), abs=1e-15
        )


def test_harmonic_derivatives_match_finite_differences():
    h = Harmonics(0.3, (0.5, -0.2), (1.3, 4.0), (0.1, -0.7))
    step = 1e-5
    for t in (0.0, 0.37, 2.9):
        value, first, second, third = h.derivatives(t, 3)
        plus, minus = h.derivatives(t + step, 2), h.derivatives(t - step, 2)
        assert first == pytest.approx((plus[0] - minus[0]) / (2 * step), rel=1e-8)
        assert second == pytest.approx((plus[1] - minus[1]) / (2 * step), rel=1e-8)
        assert third == pytest.approx((plus[2] - minus[2]) / (2 * step), rel=1e-7)
        assert value == pytest.approx(0.3 + 0.5 * math.cos(1.3 * t + 0.1) - 0.2 * math.cos(4.0 * t - 0.7))


def test_harmonics_need_matching_lengths():
    with pytest.raises(ValueError, match="as many amplitudes, frequencies and phases"):
        Harmonics(0.0, (1.0,), (1.0, 2.0), (0.0,))


def synthetic_series(force_error, time):
    n = len(time)
    return {
        "time": time,
        "motion_error": np.linspace(-1e-3, 1e-3, n).reshape(n, 1),
        "force_error": np.asarray(force_error, dtype=float).reshape(n, 1),
        "parameter_estimate": np.tile([1.0, 2.0, 3.0], (n, 1)),
        "friction_estimate": np.full((n, 1), 0.2),
    }


def test_metrics_leave_out_t0_and_split_at_2s():
    time = np.arange(0.0, 4.0 + 1e-9, 0.5)  # 0, 0.5, ..., 4.0
    force_error = np.array([10.0, 1.0, -1.0, 1.0, -3.0, 3.0, -3.0, 3.0, -3.0])
    m = compute_metrics(synthetic_series(force_error, time))
    assert m["rms_e_f"] == pytest.approx(math.sqrt((3 * 1 + 5 * 9) / 8))
    assert m["max_e_f"] == 3.0
    assert m["rms_e_f_after_2s"] == pytest.approx(3.0)
    assert m["max_e_p"] == pytest.approx(1e-3)
    assert m["rms_e_p"] == pytest.approx(math.sqrt(np.mean(np.linspace(-1e-3, 1e-3, 9) ** 2)))
    assert m["final_beta_hat"] == [1.0, 2.0, 3.0]
    assert m["final_mu_hat"] == [0.2]
    assert m["diverged"] is False and m["divergence_time"] is None


def test_divergence_is_the_first_large_error_or_the_plant_stopping():
    time = np.arange(0.0, 2.0 + 1e-9, 0.5)
    force_error = [60.0, 1.0, 51.0, 70.0, 1.0]
    assert compute_metrics(synthetic_series(force_error, time))["divergence_time"] == 1.0
    assert compute_metrics(synthetic_series(force_error, time), fault_time=0.7)["divergence_time"] == 0.7
    assert compute_metrics(synthetic_series([0.0] * 5, time), fault_time=1.9)["diverged"] is True


def test_estimate_errors_are_final_minus_true_element_by_element():
    m = compute_metrics(synthetic_series([0.0] * 3, np.array([0.0, 0.5, 1.0])))
    errors = estimate_errors(m, [0.5, 2.5, 3.0], [0.25])
    assert errors["final_beta_hat_error"] == pytest.approx([0.5, -0.5, 0.0])
    assert errors["final_mu_hat_error"] == pytest.approx([-0.05])
    with pytest.raises(ValueError, match="final_beta_hat has 3 elements, the true values 2"):
        estimate_errors(m, [0.5, 2.5], [0.25])
