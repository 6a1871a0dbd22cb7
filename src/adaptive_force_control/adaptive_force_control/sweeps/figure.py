"""sweep_map.png: a metric over a sweep's cells, with the diverged, failed and not-run cells marked.

Two grid axes give a heatmap (first axis across, second up, ticks at the values), one axis a
line over its values, cases a bar per case. Every cell with a value is coloured or plotted;
a diverged cell (its metric is over the run up to its end) is hatched or crossed, a cell
without a value (failed, not run) is labelled. More than two axes give no figure.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.colors import LogNorm, Normalize

from adaptive_force_control.sweeps.definition import format_value
from adaptive_force_control.sweeps.rows import DIVERGED, STABLE, SweepRow
from adaptive_force_control.sweeps.sweep import SweepResult

#: a value range wider than this ratio is shown on a logarithmic scale
LOG_SCALE_RATIO = 10.0
#: heatmaps up to this many cells write each cell's value in it
ANNOTATED_CELLS = 120
FIGURE_NAME = "sweep_map.png"
#: cells whose colour is below this fraction of viridis' range get white text
DARK_BELOW = 0.5


def metric_label(metric: str) -> str:
    unit = "N" if "e_f" in metric else "m" if "e_p" in metric else "s"
    return f"{metric} ({unit})"


def _value(row: SweepRow, metric: str) -> float:
    value = row.value(metric)
    return np.nan if value is None else float(value)


def _norm(values: np.ndarray) -> Normalize:
    finite = values[np.isfinite(values)]
    if finite.size and finite.min() > 0.0 and finite.max() > LOG_SCALE_RATIO * finite.min():
        return LogNorm(finite.min(), finite.max())
    return Normalize(*(finite.min(), finite.max()) if finite.size else (0.0, 1.0))


def _mark(row: SweepRow) -> str:
    """The text a cell without a plain value carries."""
    if row.status == DIVERGED:
        at = row.metrics.get("divergence_time")
        return "diverged" if at is None else f"diverged\nt={at:.3g} s"
    return row.status


def _heatmap(ax: plt.Axes, result: SweepResult, metric: str) -> None:
    (x_key, x_values), (y_key, y_values) = result.definition.axes.items()
    grid = np.array(result.rows, dtype=object).reshape(len(x_values), len(y_values)).T
    values = np.vectorize(lambda row: _value(row, metric), otypes=[float])(grid)
    norm = _norm(values)
    mesh = ax.pcolormesh(np.ma.masked_invalid(values), cmap="viridis", norm=norm, edgecolors="white", linewidth=0.5)
    ax.figure.colorbar(mesh, ax=ax, label=metric_label(metric))
    annotate = values.size <= ANNOTATED_CELLS
    for (j, i), row in np.ndenumerate(grid):
        if row.status == DIVERGED:
            ax.add_patch(plt.Rectangle((i, j), 1, 1, fill=False, hatch="xx", edgecolor="red", linewidth=0))
        if annotate and (row.status != STABLE or np.isfinite(values[j, i])):
            text = f"{values[j, i]:.3g}" if row.status == STABLE else _mark(row)
            dark = row.status == STABLE and norm(values[j, i]) < DARK_BELOW
            ax.text(i + 0.5, j + 0.5, text, ha="center", va="center", fontsize=7, color="white" if dark else "black")
    ax.set_xticks(np.arange(len(x_values)) + 0.5, [format_value(v) for v in x_values])
    ax.set_yticks(np.arange(len(y_values)) + 0.5, [format_value(v) for v in y_values])
    ax.set_xlabel(x_key)
    ax.set_ylabel(y_key)


def _positions(values: list) -> tuple[np.ndarray, bool]:
    """Numeric axis values (one-element lists unwrapped) as they are, others as 0, 1, 2, ..."""
    plain = [v[0] if isinstance(v, list) and len(v) == 1 else v for v in values]
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in plain):
        return np.array(plain, dtype=float), True
    return np.arange(len(values), dtype=float), False


def _line(ax: plt.Axes, result: SweepResult, metric: str) -> None:
    ((key, axis_values),) = result.definition.axes.items()
    x, numeric = _positions(axis_values)
    y = np.array([_value(row, metric) for row in result.rows])
    ax.plot(x, y, "o-", color="tab:blue", label="cells")
    diverged = np.array([row.status == DIVERGED for row in result.rows])
    if diverged.any():
        ax.plot(x[diverged], y[diverged], "x", color="red", markersize=12, mew=2, label=DIVERGED)
    for position, row in zip(x, result.rows, strict=True):
        if row.status not in (STABLE, DIVERGED):
            ax.axvline(position, color="grey", linestyle=":")
            ax.annotate(row.status, (position, 0.02), xycoords=("data", "axes fraction"), rotation=90, fontsize=7)
    if not numeric:
        ax.set_xticks(x, [format_value(v) for v in axis_values])
    if isinstance(_norm(y), LogNorm):
        ax.set_yscale("log")
    ax.set_xlabel(key)
    ax.set_ylabel(metric_label(metric))
    ax.legend()


def _bars(ax: plt.Axes, result: SweepResult, metric: str) -> None:
    y = np.array([_value(row, metric) for row in result.rows])
    x = np.arange(len(result.rows))
    bars = ax.bar(x, np.nan_to_num(y), color="tab:blue")
    for bar, row, value in zip(bars, result.rows, y, strict=True):
        if row.status == DIVERGED:
            bar.set_hatch("xx")
            bar.set_edgecolor("red")
        centre = bar.get_x() + bar.get_width() / 2
        if np.isfinite(value) and row.status != STABLE:  # above its bar
            ax.annotate(_mark(row).replace("\n", " "), (centre, value), ha="center", va="bottom", fontsize=7)
        elif not np.isfinite(value):  # no bar: at the bottom
            ax.annotate(_mark(row), (centre, 0.02), xycoords=("data", "axes fraction"), ha="center", fontsize=7)
    ax.set_xticks(x, [row.name for row in result.rows], rotation=30, ha="right")
    if isinstance(_norm(y), LogNorm):
        ax.set_yscale("log")
    ax.set_ylabel(metric_label(metric))


def plot_sweep(result: SweepResult, metric: str, out_dir: Path) -> Path | None:
    """Write sweep_map.png of ``metric``; None (and no file) for a grid of more than two axes."""
    axes = result.definition.axes
    if axes is not None and len(axes) > 2:
        return None
    figure, ax = plt.subplots(figsize=(7.5, 5.5))
    if axes is None:
        _bars(ax, result, metric)
    elif len(axes) == 2:
        _heatmap(ax, result, metric)
    else:
        _line(ax, result, metric)
    status = "" if result.complete else " (incomplete)"
    ax.set_title(f"sweep {result.definition.name}: {metric}, {result.duration:g} s per cell{status}")
    figure.tight_layout()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / FIGURE_NAME
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path
