"""Writing and reading a run's outputs: the time series as CSV, the metrics as JSON."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

_COLUMN = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)(\[(?P<index>\d+)\])?$")


def write_series_csv(series: dict[str, np.ndarray], path: Path) -> None:
    """One row per sample; a vector signal v becomes the columns v[0], v[1], ..."""
    names, columns = [], []
    for name, values in series.items():
        values = np.asarray(values, dtype=float)
        if values.ndim == 1:
            names.append(name)
            columns.append(values)
        else:
            for i in range(values.shape[1]):
                names.append(f"{name}[{i}]")
                columns.append(values[:, i])
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        writer.writerows(zip(*(column.tolist() for column in columns), strict=True))


def read_series_csv(path: Path) -> dict[str, np.ndarray]:
    """Inverse of write_series_csv: scalar columns as (N,), indexed columns as (N, d)."""
    with Path(path).open(newline="") as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], np.array(rows[1:], dtype=float).reshape(len(rows) - 1, len(rows[0]))
    grouped: dict[str, list[tuple[int, np.ndarray]]] = {}
    scalars: set[str] = set()
    for position, column in enumerate(header):
        match = _COLUMN.match(column)
        if match is None:
            raise ValueError(f"{path}: unexpected column name {column!r}")
        name = match["name"]
        if match["index"] is None:
            scalars.add(name)
            grouped[name] = [(0, body[:, position])]
        else:
            grouped.setdefault(name, []).append((int(match["index"]), body[:, position]))
    series = {}
    for name, parts in grouped.items():
        if name in scalars:
            series[name] = parts[0][1]
        else:
            series[name] = np.column_stack([values for _, values in sorted(parts, key=lambda part: part[0])])
    return series


def write_json(data: dict[str, Any], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
