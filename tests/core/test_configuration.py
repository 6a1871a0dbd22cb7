"""Bad configuration is refused before anything runs, with the offending key named."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.cli import main

SCENARIOS = Path("config/scenarios")


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(textwrap.dedent(text))
    return path


@pytest.mark.parametrize("name", ["baseline", "no_adaptation", "kf_0", "kf_0p04", "gf_0p5", "gf_1"])
def test_shipped_scenarios_load(name):
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    assert scenario.name == name
    assert scenario.duration == 10.0


def test_empty_file_is_the_paper_baseline(tmp_path):
    defaults = load_scenario(write(tmp_path, "{}\n"))
    baseline = load_scenario(SCENARIOS / "baseline.yaml")
    assert defaults.plant == baseline.plant
    assert defaults.controller == baseline.controller
    assert defaults.trajectory == baseline.trajectory


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (
            "adaptive_controller:\n  ros__parameters:\n    force_gian: [0.02]\n",
            "adaptive_controller.force_gian: unknown parameter",
        ),
        (
            "adaptive_controller:\n  ros__parameters:\n    tracking_gain: [500, 500]\n",
            "adaptive_controller.tracking_gain: expected a float, got 500 (write 1.0, not 1",
        ),
        (
            "adaptive_controller:\n  ros__parameters:\n    position_gain: [-5000.0]\n",
            "adaptive_controller.position_gain: must be >= 0.0, got -5000.0",
        ),
        (
            "adaptive_controller:\n  ros__parameters:\n    motion_error_gain: [0.0]\n",
            "motion_error_gain: must be positive",
        ),
        (
            "adaptive_controller:\n  ros__parameters:\n    force_gain: [0.2]\n",
            "adaptive_controller.force_gain: K_f = [0.2] is not below Property 6's bound",
        ),
        (
            "adaptive_controller:\n  ros__parameters:\n    force_gain: [0.02, 0.02]\n",
            "force_gain: expected 1 values, got 2",
        ),
        ("adaptive_controller:\n  ros__parameters:\n    adaptation: 1\n", "adaptation: expected true or false, got 1"),
        (
            "adaptive_controller:\n  ros__parameters:\n    friction_compensation: guessed\n",
            "friction_compensation: must be one of ['estimated', 'known', 'measured']",
        ),
        ("plant_sim:\n  ros__parameters:\n    substeps: 2.0\n", "plant_sim.substeps: expected an integer, got 2.0"),
        (
            "plant_sim:\n  ros__parameters:\n    elbow: sideways\n",
            "plant_sim.elbow: must be one of ['up', 'down', 'seed']",
        ),
        ("plant_sim:\n  ros__parameters:\n    parameters: [0.3, 0.3]\n", "plant_sim.parameters: expected 3 values"),
        ("planet_sim:\n  ros__parameters:\n    substeps: 2\n", "planet_sim: unknown section"),
        ("plant_sim:\n  substeps: 2\n", "plant_sim: expected exactly one key 'ros__parameters'"),
        ("/**:\n  ros__parameters:\n    sample_time: -0.005\n", "/**.sample_time: must be >= 1e-09"),
        ("/**:\n  ros__parameters:\n    joints: [a, a]\n", "joints: joint names must be distinct"),
        (
            "trajectory:\n  ros__parameters:\n    force:\n      r_f:\n        offset: 2.0\n",
            "lambda_d must stay negative (pressing on the surface)",
        ),
        (
            "trajectory:\n  ros__parameters:\n    motion:\n      r_p:\n        offset: 0.5\n",
            "r_pd leaves the surface's range",
        ),
        (
            "trajectory:\n  ros__parameters:\n    motion:\n      r_p:\n        phases: [0.0, 1.0]\n",
            "amplitudes/frequencies/phases: need equal lengths",
        ),
        ("experiment:\n  ros__parameters:\n    duration: 0.0\n", "experiment.duration: must be >= 1e-09"),
        ("plant_sim: [\n", "not valid YAML"),
    ],
)
def test_bad_configuration_names_the_key(tmp_path, text, fragment):
    with pytest.raises(ConfigError) as error:
        load_scenario(write(tmp_path, text))
    assert fragment in str(error.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="no such parameter file"):
        load_scenario(tmp_path / "nope.yaml")


def test_overrides_are_validated_too():
    baseline = load_scenario(SCENARIOS / "baseline.yaml")
    with pytest.raises(ConfigError, match=r"adaptive_controller\.force_gain"):
        override_scenario(baseline, {"controller": {"force_gain": [0.5]}})
    with pytest.raises(ConfigError, match=r"plant_sim\.substeps: must be >= 1"):
        override_scenario(baseline, {"plant": {"substeps": 0}})


def test_cli_refuses_bad_configuration_before_writing_anything(tmp_path, capsys):
    bad = write(tmp_path, "adaptive_controller:\n  ros__parameters:\n    tracking_gain: [500, 500]\n")
    out = tmp_path / "out"
    assert main(["--scenario", str(bad), "--out", str(out), "--quiet"]) == 2
    assert "configuration error: adaptive_controller.tracking_gain" in capsys.readouterr().err
    assert not out.exists()


def test_cli_help_lists_the_modes():
    result = subprocess.run(
        [sys.executable, "-m", "adaptive_force_control.runners.cli", "--help"],
        capture_output=True,
        text=True,
        check=True,
    )
    for option in ("--paper", "--scenario", "--out", "--duration", "--in-process", "--sensitivity"):
        assert option in result.stdout
