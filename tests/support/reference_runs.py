"""Recorded numbers of every shipped scenario, to hold the core to them as it is made faster.

    cd tests && ../.venv/bin/python -m support.reference_runs   (rewrites the file)

Each shipped scenario runs in-process for REFERENCE_DURATION; every REFERENCE_STRIDE-th
sample of the series in REFERENCE_COLUMNS is stored, with how the run ended. The file was
written by the core before issue 10's speed work (commit 4c80551); a change that moves these
numbers by more than 1e-10 changes what the stack computes and must say why.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import RunResult, run
from support.paths import ROOT, SCENARIOS

SCENARIO_DIRECTORY = SCENARIOS
REFERENCE_FILE = ROOT / "tests" / "data" / "reference_runs.json"
REFERENCE_DURATION = 1.0
REFERENCE_STRIDE = 10
REFERENCE_COLUMNS = (
    "q",
    "qd",
    "torque",
    "normal_force",
    "motion_error",
    "parameter_estimate",
    "friction_estimate",
    "q_sigma_min",
)


def shipped_scenarios() -> list[Path]:
    return sorted(SCENARIO_DIRECTORY.glob("*.yaml"))


def reference_run(path: Path) -> RunResult:
    scenario = load_scenario(path)
    return run(override_scenario(scenario, {"experiment": {"duration": REFERENCE_DURATION}}))


def fingerprint(result: RunResult) -> dict:
    """The stored part of a run: how it ended and every REFERENCE_STRIDE-th row of REFERENCE_COLUMNS."""
    return {
        "termination": result.termination,
        "samples": len(result.time),
        "series": {name: result.series[name][::REFERENCE_STRIDE].tolist() for name in REFERENCE_COLUMNS},
    }


def main() -> None:
    data = {path.stem: fingerprint(reference_run(path)) for path in shipped_scenarios()}
    REFERENCE_FILE.write_text(json.dumps(data, indent=None) + "\n")
    print(f"wrote {REFERENCE_FILE} ({len(data)} scenarios)", file=sys.stderr)


def max_deviation(recorded: dict, result: RunResult) -> dict[str, float]:
    """Largest |now - recorded| per column (inf where the shapes differ)."""
    now = fingerprint(result)["series"]
    deviation = {}
    for name, values in recorded["series"].items():
        a, b = np.asarray(values, dtype=float), np.asarray(now[name], dtype=float)
        deviation[name] = float(np.max(np.abs(a - b))) if a.shape == b.shape else float("inf")
    return deviation


if __name__ == "__main__":
    main()
