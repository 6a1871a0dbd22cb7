"""Comparing analysed runs: one metrics table (CSV, Markdown, JSON) and overlaid figures.

Each run is a label, its metrics (exactly its own metrics.json) and, for the figures, its
time series (time from the motion's start). Runs may differ in length and sample time.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from adaptive_force_control.analysis.results_io import write_json

#: (metrics key, Markdown header) of the table's columns, in order; a key no run has is left out
COLUMNS = (
    ("samples", "samples"),
    ("simulated_time", "last t (s)"),
    ("sample_interval", "median T (s)"),
    ("termination", "termination"),
    ("diverged", "diverged"),
    ("divergence_time", "diverged at (s)"),
    ("rms_e_p", "rms e_p (m)"),
    ("max_e_p", "max e_p (m)"),
    ("rms_e_f", "rms e_f (N)"),
    ("max_e_f", "max e_f (N)"),
    ("rms_e_p_after_2s", "rms e_p t>=2 (m)"),
    ("rms_e_f_after_2s", "rms e_f t>=2 (N)"),
    ("true_rms_e_p", "true rms e_p (m)"),
    ("true_max_e_p", "true max e_p (m)"),
    ("true_rms_e_f", "true rms e_f (N)"),
    ("true_max_e_f", "true max e_f (N)"),
    ("true_rms_e_f_after_2s", "true rms e_f t>=2 (N)"),
    ("final_beta_hat", "final beta_hat"),
    ("final_mu_hat", "final mu_hat"),
    ("plant_beta", "true beta"),
    ("plant_mu", "true mu"),
    ("final_beta_hat_error", "beta_hat - beta"),
    ("final_mu_hat_error", "mu_hat - mu"),
    ("plant_parameters_source", "true beta, mu from"),
)


def default_labels(bags: Sequence[Path]) -> list[str]:
    """Each bag's folder name (its file name's stem where bags share a folder), made unique."""
    folders = [Path(bag).resolve().parent for bag in bags]
    names = [
        folder.name if folders.count(folder) == 1 and folder.name else Path(bag).stem
        for bag, folder in zip(bags, folders, strict=True)
    ]
    labels: list[str] = []
    for name in names:
        label, copy = name, 1
        while label in labels:
            copy += 1
            label = f"{name}-{copy}"
        labels.append(label)
    return labels


def check_labels(labels: Sequence[str], runs: int) -> None:
    """Raise ValueError unless there is one label per run, each unique and usable as a folder name."""
    if len(labels) != runs:
        raise ValueError(f"--labels: {len(labels)} given for {runs} bags: give one label per bag")
    for label in labels:
        if label in ("", ".", "..") or "/" in label or "\\" in label:
            raise ValueError(f"--labels: {label!r} cannot name a folder")
        if labels.count(label) > 1:
            raise ValueError(f"--labels: {label!r} is given {labels.count(label)} times: each run needs its own")


def table_columns(runs: dict[str, dict[str, Any]]) -> list[str]:
    """The COLUMNS keys that at least one run's metrics hold."""
    return [key for key, _ in COLUMNS if any(key in metrics for metrics in runs.values())]


def _csv_cell(value: Any) -> str:
    """A metric as CSV text: floats in full (repr round-trips), booleans as in JSON, None empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _not_made_text(metrics: dict[str, Any]) -> str:
    return "; ".join(f"{entry['item']}: {entry['reason']}" for entry in metrics.get("not_made", []))


def _list_widths(runs: dict[str, dict[str, Any]]) -> dict[str, int]:
    """The number of CSV columns of each list-valued table column: its longest list."""
    widths: dict[str, int] = {}
    for key in table_columns(runs):
        lists = [metrics[key] for metrics in runs.values() if isinstance(metrics.get(key), list)]
        if lists:
            widths[key] = max(len(values) for values in lists)
    return widths


def _csv_row(label: str, metrics: dict[str, Any], keys: Sequence[str], widths: dict[str, int]) -> list[str]:
    row = [label, metrics["bag"]]
    for key in keys:
        value = metrics.get(key)
        if key in widths:
            values = value if isinstance(value, list) else []
            row += [_csv_cell(values[i]) if i < len(values) else "" for i in range(widths[key])]
        else:
            row.append(_csv_cell(value))
    return [*row, _not_made_text(metrics)]


def write_comparison_csv(runs: dict[str, dict[str, Any]], path: Path) -> None:
    """One row per run: label, bag, the table's metrics (a list v as v[0], v[1], ...), what was not made."""
    keys, widths = table_columns(runs), _list_widths(runs)
    header = ["label", "bag"]
    for key in keys:
        header += [f"{key}[{i}]" for i in range(widths[key])] if key in widths else [key]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([*header, "not_made"])
        writer.writerows(_csv_row(label, metrics, keys, widths) for label, metrics in runs.items())


def _md_cell(value: Any) -> str:
    """A metric as Markdown table text (4 significant digits; a literal | escaped)."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_md_cell(element) for element in value)
    return str(value).replace("|", "\\|")


def render_comparison_md(runs: dict[str, dict[str, Any]], figures: Sequence[str]) -> str:
    """comparison.md: the metrics table, what each run could not make and why, the figures."""
    keys = table_columns(runs)
    headers = dict(COLUMNS)
    lines = [
        f"# Comparison of {len(runs)} recorded runs",
        "",
        "One row per run, from its own `<label>/metrics.json` (SI units, 4 significant digits here; in full in "
        "comparison.csv and comparison.json). Time counts from each run's motion start; force metrics leave "
        "out t = 0; `-`: none (not in that run's bag, or no sample for it).",
        "",
        "| run | bag | " + " | ".join(headers[key] for key in keys) + " |",
        "|" + "---|" * (len(keys) + 2),
    ]
    for label, metrics in runs.items():
        cells = [_md_cell(label), _md_cell(metrics["bag"]), *(_md_cell(metrics.get(key)) for key in keys)]
        lines.append("| " + " | ".join(cells) + " |")
    missing = [(label, entry) for label, metrics in runs.items() for entry in metrics.get("not_made", [])]
    stopped = {
        label: metrics["termination_message"] for label, metrics in runs.items() if metrics["termination_message"]
    }
    if stopped:
        lines += ["", "## Runs the plant stopped", ""]
        lines += [f"- {label}: {message}" for label, message in stopped.items()]
    if missing:
        lines += ["", "## Not made", ""]
        lines += [f"- {label}: {entry['item']}: {entry['reason']}" for label, entry in missing]
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"- [{figure}]({figure})" for figure in figures]
    return "\n".join(lines) + "\n"


def _ended_early(metrics: dict[str, Any]) -> bool:
    """Whether a run counts as ended early in the overlays: short of --duration, stopped by the plant, or diverged."""
    return metrics["termination"] != "completed" or bool(metrics["termination_message"] or metrics["diverged"])


def write_comparison(
    runs: dict[str, dict[str, Any]], out_dir: Path, series: dict[str, dict[str, np.ndarray]] | None = None
) -> list[Path]:
    """comparison.csv, comparison.md, comparison.json and (with ``series``) the overlaid figures in out_dir."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures: list[Path] = []
    if series is not None:
        from adaptive_force_control.analysis.figures import plot_overlays

        figures = plot_overlays(
            series,
            out_dir,
            early=[_ended_early(metrics) for metrics in runs.values()],
            true_parameters=[metrics.get("plant_beta") for metrics in runs.values()],
            true_friction=[metrics.get("plant_mu") for metrics in runs.values()],
        )
    names = [path.name for path in figures]
    write_comparison_csv(runs, out_dir / "comparison.csv")
    (out_dir / "comparison.md").write_text(render_comparison_md(runs, names))
    data = {
        "columns": table_columns(runs),
        "runs": [
            {"label": label, "bag": metrics["bag"], "metrics_file": f"{label}/metrics.json", "metrics": metrics}
            for label, metrics in runs.items()
        ],
        "figures": names,
    }
    write_json(data, out_dir / "comparison.json")
    return [out_dir / "comparison.csv", out_dir / "comparison.md", out_dir / "comparison.json", *figures]
