"""analyze_bag on several bags: each run's own analysis, their comparison table and overlaid figures.

The bags are real: ./run.sh through the ROS 2 graph (lockstep K_f = 0.02 and 0.04, and a
free-running rehearsal with the plant's ground truth), made once for the module. A robot's
bag is stood in for by the rehearsal's filtered to a robot's topics (no ground truth, no
/clock, no simulator parameters).
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from adaptive_force_control.configuration.scenario import load_scenario
from adaptive_force_control_ros.analysis.analyze_bag import main
from adaptive_force_control_ros.analysis.bag_comparison import default_labels
from adaptive_force_control_ros.bags.bag_parameters import PARAMETERS_RECORD, parameters_metadata
from support.bag_files import copy_bag
from support.ros_processes import ROOT, isolated_env, run_sh

SCENARIOS = ROOT / "config" / "scenarios"
DURATION = "2"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
OVERLAYS = [
    "overlay_normal_force.png",
    "overlay_force_error.png",
    "overlay_motion_error.png",
    "overlay_parameter_estimates.png",
    "overlay_friction_estimate.png",
    "overlay_torque.png",
]
#: what a real robot's bag holds: its driver's topics and the controller's and trajectory's
ROBOT_TOPICS = {
    "/joint_states",
    "/ft_sensor/wrench",
    "/reference",
    "/effort_controller/commands",
    "/adaptive_controller/estimates",
    "/adaptive_controller/signals",
}
#: metrics computed from the measured signals alone (equal for a bag and its filtered copy)
MEASURED = ("samples", "sample_interval", "simulated_time", "rms_e_p", "max_e_p", "rms_e_f", "max_e_f")


def make_bag(out: Path, *args: str) -> Path:
    result = run_sh([*args, "--duration", DURATION, "--out", str(out), "--no-figures"])
    assert result.returncode == 0, result.stdout + result.stderr
    return out / "run.mcap"


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("bags")
    made = {
        "kf_0p02": make_bag(root / "kf_0p02", "--scenario", str(SCENARIOS / "baseline.yaml")),
        "kf_0p04": make_bag(root / "kf_0p04", "--scenario", str(SCENARIOS / "kf_0p04.yaml")),
        "rehearsal": make_bag(root / "rehearsal", "--free-running"),
    }
    made["robot"] = copy_bag(made["rehearsal"], root / "robot" / "run.mcap", lambda topic: topic in ROBOT_TOPICS)
    return made


def analyze_bag(*args: object) -> subprocess.CompletedProcess:
    """analyze_bag as a user runs it: its own process."""
    return subprocess.run(
        [sys.executable, "-m", "adaptive_force_control_ros.analysis.analyze_bag", *map(str, args)],
        env=isolated_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )


def read_json(path: Path) -> dict:
    return json.loads(path.read_text())


def csv_rows(path: Path) -> dict[str, dict[str, str]]:
    with path.open(newline="") as handle:
        return {row["label"]: row for row in csv.DictReader(handle)}


def metric_of_column(metrics: dict, column: str) -> object:
    """The metrics.json value a comparison.csv column holds (``key[i]``: element i of a list)."""
    key, _, index = column.partition("[")
    value = metrics.get(key)
    return value[int(index.rstrip("]"))] if index and value is not None else value


def parse_cell(cell: str) -> object:
    """CSV text back to the metric: empty is None, JSON literals and numbers as such, else text."""
    if cell == "":
        return None
    try:
        return json.loads(cell)
    except json.JSONDecodeError:
        return cell


def assert_table_rows_are_the_runs_metrics(out: Path, labels: list[str]) -> dict[str, dict]:
    rows = csv_rows(out / "comparison.csv")
    assert list(rows) == labels
    runs = {label: read_json(out / label / "metrics.json") for label in labels}
    for label, metrics in runs.items():
        row = rows[label]
        assert row["bag"] == metrics["bag"]
        for column, cell in row.items():
            if column not in ("label", "bag", "not_made"):
                assert parse_cell(cell) == metric_of_column(metrics, column), (label, column)
    comparison = read_json(out / "comparison.json")
    assert [run["label"] for run in comparison["runs"]] == labels
    assert all(run["metrics"] == runs[run["label"]] for run in comparison["runs"])
    return runs


def test_two_gains_compare_in_overlaid_figures_and_one_table_of_each_runs_own_metrics(bags, tmp_path):
    out = tmp_path / "comparison"
    scenario = SCENARIOS / "baseline.yaml"
    assert main([str(bags["kf_0p02"]), str(bags["kf_0p04"]), "--out", str(out), "--scenario", str(scenario)]) == 0

    for name in OVERLAYS:
        image = (out / name).read_bytes()
        assert image[:8] == PNG_SIGNATURE and len(image) > 10_000, name
    assert (out / "kf_0p02" / "fig06_parameter_estimates.png").is_file()
    runs = assert_table_rows_are_the_runs_metrics(out, ["kf_0p02", "kf_0p04"])
    low, high = runs["kf_0p02"], runs["kf_0p04"]
    assert low["samples"] == high["samples"] == 401
    assert low["rms_e_f"] != high["rms_e_f"] and low["final_beta_hat"] != high["final_beta_hat"]
    assert high["rms_e_f"] < low["rms_e_f"]  # the larger force gain tracks the force closer (Fig. 11)
    true_beta = load_scenario(scenario).plant["parameters"]
    assert low["plant_beta"] == high["plant_beta"] == true_beta
    errors = [final - true for final, true in zip(low["final_beta_hat"], true_beta, strict=True)]
    assert low["final_beta_hat_error"] == pytest.approx(errors)
    markdown = (out / "comparison.md").read_text()
    assert "| kf_0p02 | " in markdown and "| kf_0p04 | " in markdown
    assert all(f"({name})" in markdown for name in OVERLAYS)

    for label in runs:  # each row also equals a single-bag analyze_bag of that bag
        single = tmp_path / f"single_{label}"
        assert main([str(bags[label]), "--out", str(single), "--scenario", str(scenario), "--no-figures"]) == 0
        assert read_json(single / "metrics.json") == runs[label]
        assert (single / "timeseries.csv").read_bytes() == (out / label / "timeseries.csv").read_bytes()


def test_a_robots_bag_gives_the_metrics_it_holds_and_names_what_it_could_not_make(bags, tmp_path, capsys):
    assert main([str(bags["robot"]), "--out", str(tmp_path / "robot"), "--no-figures"]) == 0
    printed = capsys.readouterr().out
    assert main([str(bags["rehearsal"]), "--out", str(tmp_path / "rehearsal"), "--no-figures"]) == 0
    robot, rehearsal = (
        read_json(tmp_path / "robot" / "metrics.json"),
        read_json(tmp_path / "rehearsal" / "metrics.json"),
    )

    assert {key: robot[key] for key in MEASURED} == {key: rehearsal[key] for key in MEASURED}
    assert "true_rms_e_f" in rehearsal and not any(key.startswith("true_") for key in robot)
    reasons = {entry["item"]: entry["reason"] for entry in robot["not_made"]}
    assert "/plant_sim/ground_truth" in reasons["true motion and force errors (true_* metrics)"]
    parameters_item = "estimates vs true parameters (true beta, mu in the figures; final_*_hat_error)"
    assert reasons[parameters_item] == "no true parameters (no plant_sim parameters in the bag, no --scenario)"
    assert "final_beta_hat_error" not in robot and robot["final_beta_hat"]
    assert "true motion and force errors" not in json.dumps(rehearsal["not_made"])
    assert "not made: true motion and force errors (true_* metrics): the bag has no /plant_sim/ground_truth" in printed


def test_simulation_and_robot_of_other_lengths_and_sample_times_compare(bags, tmp_path):
    out = tmp_path / "comparison"
    assert main([str(bags[label]) for label in ("kf_0p02", "rehearsal", "robot")] + ["--out", str(out)]) == 0
    runs = assert_table_rows_are_the_runs_metrics(out, ["kf_0p02", "rehearsal", "robot"])
    assert runs["kf_0p02"]["sample_interval"] == pytest.approx(0.005)
    assert runs["robot"]["sample_interval"] != runs["kf_0p02"]["sample_interval"]
    header = next(csv.reader((out / "comparison.csv").open()))
    assert "true_rms_e_f" in header  # the rehearsal has ground truth, the others leave the cell empty
    rows = csv_rows(out / "comparison.csv")
    assert rows["robot"]["true_rms_e_f"] == "" and rows["rehearsal"]["true_rms_e_f"] != ""
    assert "/plant_sim/ground_truth" in rows["robot"]["not_made"]
    markdown = (out / "comparison.md").read_text()
    assert "- robot: true motion and force errors (true_* metrics): the bag has no /plant_sim/ground_truth" in markdown
    assert all((out / name).stat().st_size > 10_000 for name in OVERLAYS)


def test_true_values_come_from_the_bags_plant_parameters_unless_a_scenario_is_given(bags, tmp_path):
    plant = load_scenario(SCENARIOS / "baseline.yaml").plant
    recorded = {"parameters": [0.4, 0.3, 3.5], "friction": [0.25], "substeps": 1}
    record = [(PARAMETERS_RECORD, parameters_metadata("/plant_sim", recorded))]
    bag = copy_bag(bags["kf_0p02"], tmp_path / "described" / "run.mcap", metadata=record)

    assert main([str(bag), "--out", str(tmp_path / "from_bag"), "--no-figures"]) == 0
    from_bag = read_json(tmp_path / "from_bag" / "metrics.json")
    assert (from_bag["plant_beta"], from_bag["plant_mu"]) == ([0.4, 0.3, 3.5], [0.25])
    assert from_bag["plant_parameters_source"] == "bag (plant_sim parameters)"
    assert from_bag["final_mu_hat_error"] == pytest.approx([from_bag["final_mu_hat"][0] - 0.25])
    assert "estimates vs true parameters" not in json.dumps(from_bag["not_made"])

    scenario = SCENARIOS / "baseline.yaml"
    assert main([str(bag), "--out", str(tmp_path / "scenario"), "--no-figures", "--scenario", str(scenario)]) == 0
    from_scenario = read_json(tmp_path / "scenario" / "metrics.json")
    assert (from_scenario["plant_beta"], from_scenario["plant_mu"]) == (plant["parameters"], plant["friction"])
    assert from_scenario["plant_parameters_source"] == f"scenario {scenario}"


def test_a_bag_without_the_controllers_signals_is_refused_naming_them(bags, tmp_path):
    bag = copy_bag(bags["robot"], tmp_path / "no_signals.mcap", lambda topic: not topic.endswith("/signals"))
    result = analyze_bag(bag, "--out", tmp_path / "out")
    assert result.returncode == 2
    assert "no /adaptive_controller/signals messages" in result.stderr and "Traceback" not in result.stderr
    assert "no /adaptive_controller/estimates" not in result.stderr  # only the missing one is named
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["{kf_0p02}", "{missing}", "--out", "{out}"], "{missing}: no such file"),
        (["{kf_0p02}", "{kf_0p04}", "--out", "{out}", "--labels", "a"], "--labels: 1 given for 2 bags"),
        (["{kf_0p02}", "{kf_0p04}", "--out", "{out}", "--labels", "a", "a"], "--labels: 'a' is given 2 times"),
        (["{kf_0p02}", "{kf_0p04}"], "comparing 2 bags needs --out DIR"),
        (["{kf_0p02}", "--labels", "a"], "--labels names the runs of a comparison"),
    ],
)
def test_unusable_arguments_exit_2_with_the_reason(bags, tmp_path, arguments, message):
    names = {**{label: str(path) for label, path in bags.items()}, "missing": str(tmp_path / "none.mcap")}
    names["out"] = str(tmp_path / "out")
    result = analyze_bag(*(argument.format(**names) for argument in arguments))
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stderr.startswith(f"error: {message.format(**names)}")
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


def test_default_labels_are_folder_names_else_file_stems_made_unique(tmp_path):
    bags = [
        tmp_path / "a" / "run.mcap",
        tmp_path / "b" / "run.mcap",
        tmp_path / "c" / "x.mcap",
        tmp_path / "c" / "y.mcap",
    ]
    assert default_labels(bags) == ["a", "b", "x", "y"]
    assert default_labels([tmp_path / "a" / "run.mcap"] * 2) == ["run", "run-2"]
    assert default_labels([tmp_path / "1" / "a" / "run.mcap", tmp_path / "2" / "a" / "run.mcap"]) == ["a", "a-2"]
