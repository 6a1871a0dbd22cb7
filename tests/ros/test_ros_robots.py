"""Issue 9's robots through the ROS 2 graph in lockstep (./run.sh, separate processes, a real bag):
each equals the in-process run of the same scenario, sample for sample, on either plant.

Every run is isolated: its own random ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
"""

import json

import numpy as np
import pytest

from adaptive_force_control.analysis.results_io import read_series_csv
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import run
from support.ros_processes import ROOT, run_sh

SCENARIOS = ROOT / "config" / "scenarios"
#: (scenario, engine, simulated seconds); the SCARA's twin runs on the rigid plant (MuJoCo: a plane only)
RUNS = [("ur5_table", "rigid", 2.0), ("ur5_table", "mujoco", 2.0), ("scara_urdf", "rigid", 2.0)]
#: lockstep ROS vs in-process: the wrench's frame rotations cost ~1e-16 per sample
TOLERANCES = {
    "q": 1e-11,
    "qd": 1e-10,
    "torque": 1e-8,
    "normal_force": 1e-8,
    "parameter_estimate": 1e-10,
    "friction_estimate": 1e-10,
    "motion_error": 1e-11,
}


@pytest.mark.parametrize(("name", "engine", "duration"), RUNS, ids=[f"{n}-{e}" for n, e, _ in RUNS])
def test_lockstep_graph_equals_the_in_process_run(tmp_path, name, engine, duration):
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    expected = run(override_scenario(scenario, {"experiment": {"duration": duration}, "plant": {"engine": engine}}))
    assert expected.termination == "completed", expected.message
    result = run_sh(
        [
            "--scenario",
            str(SCENARIOS / f"{name}.yaml"),
            "--engine",
            engine,
            "--duration",
            str(duration),
            "--out",
            str(tmp_path),
            "--no-figures",
        ],
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    from_bag = read_series_csv(tmp_path / "timeseries.csv")
    samples = len(expected.series["time"])
    assert len(from_bag["time"]) == samples == round(duration / 0.005) + 1
    for quantity, tolerance in TOLERANCES.items():
        difference = np.max(
            np.abs(from_bag[quantity].reshape(samples, -1) - expected.series[quantity].reshape(samples, -1))
        )
        assert difference < tolerance, f"{quantity}: max difference {difference:.3g} >= {tolerance}"
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["diverged"] is False
    assert len(metrics["final_beta_hat"]) == len(expected.series["parameter_estimate"][-1])


def test_run_sh_refuses_an_unknown_engine(tmp_path):
    result = run_sh(["--engine", "bullet", "--out", str(tmp_path)], timeout=60)
    assert result.returncode == 2
    assert "plant_sim.engine" in result.stderr and "mujoco" in result.stderr
