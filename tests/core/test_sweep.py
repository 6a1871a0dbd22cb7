"""Scenario sweeps: cells equal single runs, order, failures, strict sweep files, outputs, progress, Ctrl-C, Dask."""

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from adaptive_force_control.analysis.metrics import compute_metrics
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import run
from adaptive_force_control.sweeps import cells
from adaptive_force_control.sweeps.definition import load_sweep
from adaptive_force_control.sweeps.engines import ClusterUnavailableError, open_engine
from adaptive_force_control.sweeps.figure import plot_sweep
from adaptive_force_control.sweeps.progress import ProgressBar, SilentProgress
from adaptive_force_control.sweeps.rows import DIVERGED, FAILED, NOT_RUN, STABLE, SweepRow
from adaptive_force_control.sweeps.sweep import SweepResult, run_sweep
from support.paths import ROOT

BASELINE = ROOT / "config" / "scenarios" / "baseline.yaml"
GAINS_GRID = f"""
scenario: {BASELINE}
duration: 0.3
grid:
  adaptive_controller.force_gain: [0.02, 0.04]
  adaptive_controller.force_feedback_gain: [0.0, 0.5]
"""


def sweep_file(tmp_path: Path, text: str, name: str = "trial.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def run_file(path: Path, workers: int | None = 2, batch_size: int | None = None) -> SweepResult:
    with open_engine(workers) as engine:
        return run_sweep(load_sweep(path), engine, SilentProgress, batch_size=batch_size)


def direct_metrics(changes: dict, duration: float) -> dict:
    """What a single in-process run of the same overrides measures."""
    base = override_scenario(load_scenario(BASELINE), {"experiment": {"duration": duration}})
    scenario = override_scenario(base, changes)
    result = run(scenario)
    return compute_metrics(result.series, scenario.experiment["divergence_threshold"], result.fault_time)


def test_grid_cells_through_the_pool_equal_single_runs(tmp_path):
    result = run_file(sweep_file(tmp_path, GAINS_GRID))
    assert result.complete
    expected = [(0.02, 0.0), (0.02, 0.5), (0.04, 0.0), (0.04, 0.5)]
    assert [row.index for row in result.rows] == [0, 1, 2, 3]
    for row, (force_gain, feedback_gain) in zip(result.rows, expected, strict=True):
        assert row.parameters == {
            "adaptive_controller.force_gain": force_gain,
            "adaptive_controller.force_feedback_gain": feedback_gain,
        }
        assert row.status == STABLE
        changes = {"controller": {"force_gain": [force_gain], "force_feedback_gain": [feedback_gain]}}
        assert row.metrics == direct_metrics(changes, 0.3)  # equal floats, not approximately


def test_cases_keep_file_order_and_a_failing_cell_does_not_stop_the_others(tmp_path):
    path = sweep_file(
        tmp_path,
        f"""
scenario: {BASELINE}
duration: 0.2
cases:
  - name: longest first
    experiment.duration: 0.8
  - name: tight threshold
    experiment.divergence_threshold: 0.5
  - name: nothing measured
    plant_sim.sensing.delay: 100
  - name: baseline
""",
    )
    result = run_file(path, batch_size=1)  # the first cell finishes last
    assert [row.name for row in result.rows] == ["longest first", "tight threshold", "nothing measured", "baseline"]
    assert [row.status for row in result.rows] == [STABLE, DIVERGED, FAILED, STABLE]
    assert result.rows[0].metrics["simulated_time"] == pytest.approx(0.8)
    assert result.rows[1].metrics["divergence_time"] < 0.2
    assert result.rows[2].termination == "exception" and result.rows[2].message
    assert result.rows[2].metrics == {}
    assert result.rows[3].metrics == direct_metrics({}, 0.2)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("grid:\n  adaptive_controller.force_gain: [0.02]\nworkers: 2\n", r"workers: unknown key"),
        ("grid:\n  adaptive_controller.force_gain: []\n", r"force_gain: expected a non-empty list"),
        ("grid:\n  controller.force_gain: [0.02]\n", r"expected <node>.<parameter>"),
        (
            "grid:\n  adaptive_controller.force_gain: [0.02]\ncases:\n  - name: a\n",
            r"exactly one of grid .* and cases",
        ),
        ("cases:\n  - name: a\n  - name: a\n", r"cases\[1\].name: expected a unique string"),
        ("metric: loudness\ngrid:\n  adaptive_controller.force_gain: [0.02]\n", r"metric: must be one of"),
    ],
)
def test_malformed_sweep_files_are_refused_when_read(tmp_path, body, message):
    with pytest.raises(ConfigError, match=message):
        load_sweep(sweep_file(tmp_path, f"scenario: {BASELINE}\n{body}"))


@pytest.mark.parametrize(
    ("axis", "message"),
    [
        (
            "adaptive_controller.force_gainn: [0.02, 0.03]",
            r"cell 0 \(force_gainn=0.02\): adaptive_controller.force_gainn: unknown parameter",
        ),
        (
            "adaptive_controller.force_gain: [0.02, high]",
            r"cell 1 \(force_gain=high\): adaptive_controller.force_gain: expected a float, got 'high'",
        ),
        ("plant_sim.sensing.delay: [0, 1.5]", r"cell 1 .*plant_sim.sensing.delay: expected an integer"),
        ("adaptive_controller.force_gain: [0.02, 0.5]", r"cell 1 \(force_gain=0.5\): .*Property 6's bound"),
    ],
)
def test_bad_cells_are_refused_before_any_cell_runs(tmp_path, monkeypatch, axis, message):
    def must_not_run(scenario):
        raise AssertionError("a cell ran before every cell was checked")

    monkeypatch.setattr(cells, "run", must_not_run)
    path = sweep_file(tmp_path, f"scenario: {BASELINE}\nduration: 0.2\ngrid:\n  {axis}\n")
    with pytest.raises(ConfigError, match=message):
        run_file(path, workers=1)


def test_the_command_line_writes_the_table_the_json_the_map_and_shows_progress(tmp_path):
    path = sweep_file(tmp_path, GAINS_GRID.replace("duration: 0.3", "duration: 0.2"), "gains.yaml")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "adaptive_force_control.runners.cli", "--sweep", str(path), "--out", str(out)]
    done = subprocess.run([*command, "--workers", "2"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "gains: running [" in done.stderr and "4/4 cells 100%" in done.stderr
    assert "4 cells of 0.2 s (4 stable)" in done.stdout
    with (out / "sweep.csv").open() as handle:
        table = list(csv.DictReader(handle))
    assert [row["adaptive_controller.force_gain"] for row in table] == ["0.02", "0.02", "0.04", "0.04"]
    assert [row["adaptive_controller.force_feedback_gain"] for row in table] == ["0.0", "0.5", "0.0", "0.5"]
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["complete"] and summary["cells"] == 4
    assert summary["sweep"]["definition"]["grid"]["adaptive_controller.force_gain"] == [0.02, 0.04]
    assert [float(row["rms_e_f"]) for row in table] == [row["metrics"]["rms_e_f"] for row in summary["rows"]]
    assert (out / "sweep_map.png").stat().st_size > 10_000


def test_ctrl_c_stops_the_workers_and_writes_the_cells_done(tmp_path):
    path = sweep_file(
        tmp_path, f"scenario: {BASELINE}\nduration: 1.0\ngrid:\n  plant_sim.sensing.seed: [0, 1, 2, 3, 4, 5, 6, 7]\n"
    )
    out = tmp_path / "out"
    command = [sys.executable, "-m", "adaptive_force_control.runners.cli", "--sweep", str(path), "--out", str(out)]
    process = subprocess.Popen(
        [*command, "--workers", "2", "--no-figures"],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    for line in process.stderr:
        if "running [" in line and " 0/" not in line:  # at least one cell done
            break
    os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C: to the runner and its workers
    start = time.monotonic()
    assert process.wait(timeout=60) == 130
    assert time.monotonic() - start < 10.0
    summary = json.loads((out / "sweep.json").read_text())
    statuses = [row["status"] for row in summary["rows"]]
    assert not summary["complete"]
    assert len(statuses) == 8 and STABLE in statuses and NOT_RUN in statuses
    assert set(statuses) == {STABLE, NOT_RUN}


def test_dask_cluster_gives_the_same_cells(tmp_path):
    distributed = pytest.importorskip("distributed")
    path = sweep_file(
        tmp_path, f"scenario: {BASELINE}\nduration: 0.2\ngrid:\n  adaptive_controller.force_gain: [0.02, 0.04]\n"
    )
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster,
        open_engine(cluster=cluster.scheduler_address) as engine,
    ):
        result = run_sweep(load_sweep(path), engine, SilentProgress)
    assert result.engine.startswith("Dask cluster at")
    assert [row.metrics for row in result.rows] == [
        direct_metrics({"controller": {"force_gain": [gain]}}, 0.2) for gain in (0.02, 0.04)
    ]


def test_cluster_without_distributed_names_the_package(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ClusterUnavailableError, match="pip install distributed"), open_engine(cluster="tcp://x:1"):
        pass


def test_progress_bar_prints_lines_in_a_log_and_redraws_on_a_terminal():
    log = io.StringIO()
    bar = ProgressBar("demo", 100, log)
    for _ in range(100):
        bar.advance(1)
    bar.close()
    lines = log.getvalue().splitlines()
    assert 20 <= len(lines) <= 22  # one per 5 %
    assert lines[-1].startswith("demo [########################] 100/100 cells 100% elapsed ")

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    terminal = Terminal()
    bar = ProgressBar("demo", 4, terminal)
    bar.advance(1)
    bar.close()
    assert terminal.getvalue().startswith("\rdemo [######------------------] 1/4 cells  25%")
    assert terminal.getvalue().endswith("\n") and terminal.getvalue().count("\n") == 1


def _rows(statuses: list[str]) -> list[SweepRow]:
    return [
        SweepRow(i, f"c{i}", {}, status, metrics={"rms_e_f": 0.1 * (i + 1)} if status != FAILED else {})
        for i, status in enumerate(statuses)
    ]


@pytest.mark.parametrize(
    ("body", "statuses"),
    [
        ("grid:\n  adaptive_controller.force_gain: [0.0, 0.02, 0.04]\n", [STABLE, DIVERGED, FAILED]),
        ("cases:\n  - name: a\n  - name: b\n", [STABLE, NOT_RUN]),
    ],
)
def test_one_axis_and_cases_figures(tmp_path, body, statuses):
    definition = load_sweep(sweep_file(tmp_path, f"scenario: {BASELINE}\n{body}"))
    result = SweepResult(definition, _rows(statuses), complete=False, wall_time=1.0, engine="test", duration=0.2)
    assert plot_sweep(result, "rms_e_f", tmp_path).stat().st_size > 10_000


def test_no_map_for_three_axes(tmp_path):
    axes = "".join(f"  adaptive_controller.{key}: [0.02]\n" for key in ("force_gain", "force_feedback_gain"))
    definition = load_sweep(sweep_file(tmp_path, f"scenario: {BASELINE}\ngrid:\n{axes}  experiment.duration: [0.2]\n"))
    result = SweepResult(definition, _rows([STABLE]), complete=True, wall_time=1.0, engine="test", duration=0.2)
    assert plot_sweep(result, "rms_e_f", tmp_path) is None
    assert not (tmp_path / "sweep_map.png").exists()
