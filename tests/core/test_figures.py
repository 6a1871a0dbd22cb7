"""Figures of Section 4 from synthetic time series: file names, valid PNGs, skipped comparisons, |F_t|."""

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from adaptive_force_control.analysis.figures import (
    plot_comparisons,
    plot_overlays,
    plot_run,
    tangential_force_magnitude,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SAMPLE_TIME = 0.005
TRUE_BETA = (0.363, 0.353, 3.694)
TRUE_MU = (0.2,)
R = 0.2

RUN_FIGURES = [
    "fig02_motion.png",
    "fig03_motion_error.png",
    "fig04_forces.png",
    "fig05_force_error.png",
    "fig06_parameter_estimates.png",
    "fig07_friction_estimate.png",
    "fig08_sliding_vector.png",
    "fig09_torque.png",
]
ADAPTATION_FIGURES = [
    "fig03_motion_error_adaptation.png",
    "fig05_force_error_adaptation.png",
    "fig08_sliding_vector_adaptation.png",
]
KF_FIGURES = ["fig10_motion_error_kf.png", "fig11_force_error_kf.png"]
GF_FIGURES = ["fig12_motion_error_gf.png", "fig13_force_error_gf.png"]
OVERLAY_FIGURES = [
    "overlay_normal_force.png",
    "overlay_force_error.png",
    "overlay_motion_error.png",
    "overlay_parameter_estimates.png",
    "overlay_friction_estimate.png",
    "overlay_torque.png",
]


def _column(values: np.ndarray) -> np.ndarray:
    return values.reshape(-1, 1)


def synthetic_series(error_scale: float = 1.0, duration: float = 4.0, diverge_from: float | None = None) -> dict:
    """Plausible sinusoid data with the simulator's keys and shapes; optionally blowing up after diverge_from."""
    t = np.arange(round(duration / SAMPLE_TIME) + 1) * SAMPLE_TIME
    decay = np.exp(-2.0 * t)
    growth = np.exp(12.0 * (t - diverge_from)) if diverge_from is not None else np.ones_like(t)
    r_pd = -(R * np.pi / 6) * (1 + np.cos(0.5 * np.pi * t))
    e_p = error_scale * (1e-3 * decay * np.sin(6 * t) + 1e-4 * np.sin(np.pi * t))
    lambda_d = -15 + 5 * np.cos(np.pi * t)
    e_f = error_scale * (3 * decay * np.cos(5 * t) + 0.2 * np.sin(2 * np.pi * t)) * np.maximum(growth, 1.0)
    lam = lambda_d + e_f
    theta = (r_pd + e_p) / R
    normal = np.stack([np.sin(theta), np.cos(theta)], axis=1)
    tangent = np.stack([np.cos(theta), -np.sin(theta)], axis=1)
    friction = 0.2 * np.abs(lam) * np.sign(np.sin(0.5 * np.pi * t))
    q = np.stack([0.6 + 0.3 * np.sin(0.5 * np.pi * t), 1.2 - 0.4 * np.cos(0.5 * np.pi * t)], axis=1)
    return {
        "time": t,
        "q": q,
        "qd": np.gradient(q, SAMPLE_TIME, axis=0),
        "torque": np.stack([5 * np.sin(0.5 * np.pi * t) + 2, 3 * np.cos(np.pi * t)], axis=1),
        "motion": _column(r_pd + e_p),
        "motion_velocity": _column(np.gradient(r_pd + e_p, SAMPLE_TIME)),
        "motion_reference": _column(r_pd),
        "motion_velocity_reference": _column(np.gradient(r_pd, SAMPLE_TIME)),
        "normal_force": _column(lam),
        "normal_force_reference": _column(lambda_d),
        "contact_force": lam[:, None] * normal + friction[:, None] * tangent,
        "motion_error": _column(e_p),
        "force_error": _column(e_f),
        "sliding_vector": np.stack([0.02 * np.cumsum(e_f) * SAMPLE_TIME, 50 * e_p], axis=1),
        "parameter_estimate": np.stack([b * (1 - 0.4 * decay) for b in TRUE_BETA], axis=1),
        "friction_estimate": _column(0.2 * (1 - decay)),
        "q_sigma_min": 0.1 + 0.05 * np.sin(t),
    }


@pytest.fixture(scope="module")
def runs() -> dict:
    """All scenarios of the comparison figures; gf_1 diverges and stops at t = 0.84 s."""
    return {
        "baseline": synthetic_series(),
        "no_adaptation": synthetic_series(error_scale=3.0),
        "kf_0": synthetic_series(error_scale=2.0),
        "kf_0p04": synthetic_series(error_scale=0.6),
        "gf_0p5": synthetic_series(error_scale=0.8),
        "gf_1": synthetic_series(duration=0.84, diverge_from=0.6),
    }


def assert_valid_pngs(paths: list[Path]) -> None:
    for path in paths:
        assert path.is_file()
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        assert path.stat().st_size > 10_000


def test_plot_run_writes_figures_2_to_9(tmp_path, runs):
    out_dir = tmp_path / "run"
    paths = plot_run(runs["baseline"], out_dir, "baseline", true_parameters=TRUE_BETA, true_friction=TRUE_MU)
    assert [path.name for path in paths] == RUN_FIGURES
    assert all(path.parent == out_dir for path in paths)
    assert_valid_pngs(paths)
    image = matplotlib.image.imread(paths[0])
    assert image.ndim == 3
    assert image.shape[0] > 300 and image.shape[1] > 300


def test_plot_run_without_true_values(tmp_path, runs):
    paths = plot_run(runs["no_adaptation"], tmp_path, "no adaptation")
    assert [path.name for path in paths] == RUN_FIGURES
    assert_valid_pngs(paths)


def test_plot_run_of_a_truncated_run(tmp_path, runs):
    paths = plot_run(runs["gf_1"], tmp_path, "G_f = 1", true_parameters=TRUE_BETA, true_friction=TRUE_MU)
    assert [path.name for path in paths] == RUN_FIGURES
    assert_valid_pngs(paths)


def test_plot_comparisons_writes_all_figures(tmp_path, runs):
    paths = plot_comparisons(runs, tmp_path / "comparisons")
    assert [path.name for path in paths] == ADAPTATION_FIGURES + KF_FIGURES + GF_FIGURES
    assert_valid_pngs(paths)


@pytest.mark.parametrize(
    ("names", "expected"),
    [
        (("baseline", "no_adaptation"), ADAPTATION_FIGURES),
        (("baseline", "kf_0", "kf_0p04"), KF_FIGURES),
        (("baseline", "gf_0p5", "gf_1"), GF_FIGURES),
        (("baseline", "kf_0", "gf_0p5", "gf_1"), GF_FIGURES),
        (("no_adaptation", "kf_0", "kf_0p04", "gf_0p5", "gf_1"), []),
    ],
)
def test_plot_comparisons_skips_figures_with_missing_runs(tmp_path, runs, names, expected):
    paths = plot_comparisons({name: runs[name] for name in names}, tmp_path)
    assert [path.name for path in paths] == expected
    assert sorted(path.name for path in tmp_path.iterdir()) == sorted(expected)
    assert_valid_pngs(paths)


def test_tangential_force_magnitude():
    theta = np.array([0.0, 0.4, -1.1, 2.5])
    lam = np.array([-15.0, -10.0, -20.0, 3.0])
    f_t = np.array([3.0, -2.0, 0.0, 1.5])
    normal = np.stack([np.sin(theta), np.cos(theta)], axis=1)
    tangent = np.stack([np.cos(theta), -np.sin(theta)], axis=1)
    contact_force = lam[:, None] * normal + f_t[:, None] * tangent
    np.testing.assert_allclose(tangential_force_magnitude(contact_force, lam[:, None]), np.abs(f_t), atol=1e-6)
    np.testing.assert_allclose(tangential_force_magnitude(contact_force, lam), np.abs(f_t), atol=1e-6)


def test_tangential_force_magnitude_clips_rounding_below_zero():
    contact_force = np.array([[0.0, -15.0 * (1 - 1e-12)]])
    assert tangential_force_magnitude(contact_force, np.array([-15.0]))[0] == 0.0


def test_plot_overlays_of_runs_of_different_lengths_and_sample_times(tmp_path, runs):
    coarse = {key: values[::2] for key, values in synthetic_series(duration=3.0).items()}  # T = 10 ms
    overlaid = {"sim": runs["baseline"], "robot": coarse, "diverged": runs["gf_1"]}
    paths = plot_overlays(
        overlaid,
        tmp_path,
        early=[False, False, True],
        true_parameters=[TRUE_BETA, None, TRUE_BETA],
        true_friction=[TRUE_MU, None, (0.3,)],
    )
    assert [path.name for path in paths] == OVERLAY_FIGURES
    assert_valid_pngs(paths)
