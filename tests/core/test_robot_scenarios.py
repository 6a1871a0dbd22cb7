"""The shipped robot scenarios of issue 9, in process: the SCARA's URDF twin against the analytic
SCARA, and the UR5 on the table on the rigid plant and on MuJoCo (tests/test_ros_robots.py runs
them through the ROS graph)."""

import numpy as np
import pytest

from adaptive_force_control.analysis.robot_errors import tracking_errors
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import run
from support.paths import SCENARIOS


@pytest.fixture(scope="module")
def ur5_runs():
    scenario = load_scenario(SCENARIOS / "ur5_table.yaml")
    return scenario, {
        engine: run(override_scenario(scenario, {"plant": {"engine": engine}})) for engine in ("rigid", "mujoco")
    }


@pytest.mark.parametrize("changes", [{}, {"controller": {"force_gain": [0.04]}}])
def test_the_scara_urdf_twin_gives_the_paper_numbers(changes):
    """Section 4's baseline (and K_f = 0.04) through pinocchio and the URDF: every series to 1e-9."""
    analytic = run(override_scenario(load_scenario(SCENARIOS / "baseline.yaml"), changes))
    twin = run(override_scenario(load_scenario(SCENARIOS / "scara_urdf.yaml"), changes))
    assert twin.termination == analytic.termination == "completed"
    for name, values in analytic.series.items():
        np.testing.assert_allclose(twin.series[name], values, rtol=0.0, atol=1e-9, err_msg=name)


def test_ur5_on_the_table_rigid_plant_meets_the_issue_bounds(ur5_runs):
    """After the first second: rms force error <= 5 % of the mean normal force, rms path error <= 1 mm;
    mu_hat within 10 % of mu at the end; the payload's mass estimated."""
    scenario, runs = ur5_runs
    result = runs["rigid"]
    assert result.termination == "completed"
    errors = tracking_errors(result.series, settle_time=1.0)
    assert errors["rms_force_error"] <= 0.05 * errors["mean_normal_force"]
    assert errors["rms_path_error"] <= 1e-3
    assert abs(errors["final_friction_estimate"] - 0.3) <= 0.1 * 0.3
    true_mass = 0.1879 + scenario.plant["payload.mass"]  # the wrist link's own mass and the payload
    assert result.series["parameter_estimate"][-1][0] == pytest.approx(true_mass, rel=0.05)


def test_ur5_on_the_table_mujoco_plant_stays_in_contact_and_tracks(ur5_runs):
    """The same controller on MuJoCo's soft contact: completes in contact, stable, errors reported next to
    the rigid plant's (printed with -s); bounds twice the rigid plant's requirement."""
    _, runs = ur5_runs
    result = runs["mujoco"]
    assert result.termination == "completed", result.message
    rigid, mujoco = (tracking_errors(runs[engine].series, settle_time=1.0) for engine in ("rigid", "mujoco"))
    print(f"\n{'':28s}{'rigid':>12s}{'mujoco':>12s}")
    for key in rigid:
        print(f"{key:28s}{rigid[key]:12.4g}{mujoco[key]:12.4g}")
    # it starts touching with no force (a soft contact presses only once it has penetrated), then presses
    assert np.all(result.series["normal_force"][1:] < 0.0)
    assert mujoco["rms_force_error"] <= 0.10 * mujoco["mean_normal_force"]
    assert mujoco["rms_path_error"] <= 2e-3
    assert abs(mujoco["final_friction_estimate"] - 0.3) <= 0.2 * 0.3
