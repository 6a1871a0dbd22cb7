"""A lockstep run's output folder against the in-process run of the same scenario, sample for sample."""

import json
from pathlib import Path

import numpy as np
import pytest

from adaptive_force_control.analysis.metrics import compute_metrics
from adaptive_force_control.analysis.results_io import read_series_csv
from support.paths import ROOT

BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"
SAMPLES = 2001  # 10 s at 5 ms, t = 0 included
#: lockstep ROS vs in-process, sample for sample (the wrench's frame rotations cost ~1e-16 each)
TOLERANCES = {
    "q": 1e-12,
    "qd": 1e-11,
    "torque": 1e-9,
    "normal_force": 1e-9,
    "parameter_estimate": 1e-11,
    "friction_estimate": 1e-11,
    "motion_error": 1e-12,
}
LOOP_TOPICS = {
    "/joint_states": SAMPLES,
    "/ft_sensor/wrench": SAMPLES,
    "/effort_controller/commands": SAMPLES,
    "/adaptive_controller/estimates": SAMPLES,
    "/adaptive_controller/signals": SAMPLES,
}


def assert_series_match(from_bag: dict[str, np.ndarray], reference: dict[str, np.ndarray], samples: int) -> None:
    """The first ``samples`` samples of both runs agree within TOLERANCES, on the same time grid."""
    assert len(from_bag["time"]) >= samples and len(reference["time"]) >= samples
    np.testing.assert_array_equal(np.round(from_bag["time"][:samples] / 0.005), np.arange(samples))
    for name, tolerance in TOLERANCES.items():
        ours = from_bag[name][:samples].reshape(samples, -1)
        difference = np.max(np.abs(ours - reference[name][:samples].reshape(samples, -1)))
        assert difference < tolerance, f"{name}: max difference {difference:.3g} >= {tolerance}"


def assert_run_matches_in_process(out: Path, reference: dict[str, np.ndarray]) -> None:
    """DIR/timeseries.csv of a 10 s baseline run equals the in-process series, and so do its metrics."""
    from_bag = read_series_csv(out / "timeseries.csv")
    assert len(from_bag["time"]) == len(reference["time"]) == SAMPLES
    assert_series_match(from_bag, reference, SAMPLES)
    metrics = json.loads((out / "metrics.json").read_text())
    expected = compute_metrics(reference)
    for key in ("rms_e_p", "max_e_p", "rms_e_f", "max_e_f", "rms_e_f_after_2s"):
        assert metrics[key] == pytest.approx(expected[key], rel=1e-8)
    assert metrics["diverged"] is False
