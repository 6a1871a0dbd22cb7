"""The in-process runner's command line and the files it writes."""

import json

import numpy as np
import pytest

from adaptive_force_control.analysis.results_io import read_series_csv, write_series_csv
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.cli import main
from adaptive_force_control.runners.experiment import run

METRIC_KEYS = {
    "rms_e_p",
    "max_e_p",
    "rms_e_f",
    "max_e_f",
    "rms_e_p_after_2s",
    "max_e_p_after_2s",
    "rms_e_f_after_2s",
    "max_e_f_after_2s",
    "final_beta_hat",
    "final_mu_hat",
    "diverged",
    "divergence_time",
}


def test_single_run_writes_metrics_series_and_figures(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(["--in-process", "--scenario", "config/scenarios/baseline.yaml", "--out", str(out), "--duration", "2.5"])
        == 0
    )
    assert "t =   2.50 / 2.50 s" in capsys.readouterr().err
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) >= METRIC_KEYS
    assert metrics["simulated_time"] == pytest.approx(2.5)
    assert metrics["termination"] == "completed"
    series = read_series_csv(out / "timeseries.csv")
    assert series["time"].shape == (501,)
    assert series["parameter_estimate"].shape == (501, 3)
    assert metrics["final_beta_hat"] == pytest.approx(series["parameter_estimate"][-1].tolist(), rel=1e-15)
    assert sorted(p.name for p in out.glob("fig*.png")) == [
        "fig02_motion.png",
        "fig03_motion_error.png",
        "fig04_forces.png",
        "fig05_force_error.png",
        "fig06_parameter_estimates.png",
        "fig07_friction_estimate.png",
        "fig08_sliding_vector.png",
        "fig09_torque.png",
    ]


def test_series_csv_round_trip(tmp_path):
    scenario = override_scenario(load_scenario("config/scenarios/baseline.yaml"), {"experiment": {"duration": 0.2}})
    result = run(scenario)
    write_series_csv(result.series, tmp_path / "s.csv")
    back = read_series_csv(tmp_path / "s.csv")
    assert set(back) == set(result.series)
    for name, values in result.series.items():
        np.testing.assert_array_equal(back[name].reshape(values.shape), values)


def test_runs_are_deterministic():
    scenario = override_scenario(load_scenario("config/scenarios/baseline.yaml"), {"experiment": {"duration": 0.5}})
    first, second = run(scenario), run(scenario)
    for name in first.series:
        np.testing.assert_array_equal(first.series[name], second.series[name])


def test_paper_mode_writes_every_scenario_and_the_report(tmp_path):
    out = tmp_path / "paper"
    assert main(["--paper", "--out", str(out), "--duration", "0.6", "--quiet", "--no-figures"]) == 0
    for name in ("baseline", "no_adaptation", "kf_0", "kf_0p04", "gf_0p5", "gf_1"):
        assert set(json.loads((out / name / "metrics.json").read_text())) >= METRIC_KEYS
    report = (out / "report.md").read_text()
    assert "## Claims" in report and "| baseline |" in report and "| gf_1 |" in report
    claims = json.loads((out / "claims.json").read_text())
    assert claims["not_evaluated"]["reproduced"] is False
    assert "the claims need 4.0 s" in report
