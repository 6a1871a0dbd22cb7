"""A sweep's files: sweep.csv (one row per cell, a column per parameter) and sweep.json (rows and definition)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from adaptive_force_control.analysis.results_io import write_json
from adaptive_force_control.sweeps.rows import METRICS, SweepRow, status_counts
from adaptive_force_control.sweeps.sweep import SweepResult

#: columns of sweep.csv after the index, the name and the parameters; vector metrics add v[0], v[1], ...
ROW_COLUMNS = ("status", "termination", "diverged", "divergence_time", "simulated_time", "wall_time")
METRIC_COLUMNS = (*(name for name in METRICS if name not in ROW_COLUMNS), "final_beta_hat", "final_mu_hat")


def _cell_text(value: Any) -> Any:
    """A CSV cell: lists as JSON, None as empty."""
    if value is None:
        return ""
    return json.dumps(value) if isinstance(value, list) else value


def _vector_lengths(rows: list[SweepRow]) -> dict[str, int]:
    lengths: dict[str, int] = {}
    for row in rows:
        for name in METRIC_COLUMNS:
            value = row.metrics.get(name)
            if isinstance(value, list):
                lengths[name] = max(lengths.get(name, 0), len(value))
    return lengths


def write_sweep_csv(result: SweepResult, path: Path) -> None:
    """One row per cell in file order; the parameter values as written in the sweep file."""
    parameters = result.definition.parameter_keys
    lengths = _vector_lengths(result.rows)
    metric_names = [
        f"{name}[{i}]" if name in lengths else name for name in METRIC_COLUMNS for i in range(lengths.get(name, 1))
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["index", "name", *parameters, *ROW_COLUMNS, *metric_names, "message"])
        for row in result.rows:
            fields = {
                "status": row.status,
                "termination": row.termination,
                "diverged": row.metrics.get("diverged"),
                "divergence_time": row.metrics.get("divergence_time"),
                "simulated_time": row.metrics.get("simulated_time"),
                "wall_time": row.wall_time,
            }
            metrics = []
            for name in METRIC_COLUMNS:
                value = row.metrics.get(name)
                if name in lengths:
                    values = value if isinstance(value, list) else []
                    metrics += [values[i] if i < len(values) else None for i in range(lengths[name])]
                else:
                    metrics.append(value)
            writer.writerow(
                [
                    row.index,
                    row.name,
                    *(_cell_text(row.parameters.get(key)) for key in parameters),
                    *(_cell_text(fields[name]) for name in ROW_COLUMNS),
                    *(_cell_text(value) for value in metrics),
                    row.message,
                ]
            )


def sweep_summary(result: SweepResult) -> dict[str, Any]:
    """sweep.json's content: the definition as read, how it ran, and every row."""
    return {
        "sweep": {
            "name": result.definition.name,
            "file": str(result.definition.path),
            "scenario": str(result.definition.scenario_path),
            "kind": result.definition.kind,
            "definition": result.definition.document,
        },
        "duration": result.duration,
        "engine": result.engine,
        "wall_time": result.wall_time,
        "check_time": result.check_time,
        "complete": result.complete,
        "cells": len(result.rows),
        "status_counts": status_counts(result.rows),
        "rows": [row.to_dict() for row in result.rows],
    }


def write_sweep_json(result: SweepResult, path: Path) -> None:
    write_json(sweep_summary(result), path)
