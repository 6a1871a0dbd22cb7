"""Figures of Section 4 of the paper (Figs. 2-13) from the time series of simulation runs."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

Series = dict[str, np.ndarray]

#: relative margin added around the y-range of the stable runs when a diverged run is clipped
_YLIM_MARGIN = 0.1


class _Trace(NamedTuple):
    """One curve: samples, legend label (a leading underscore hides it) and matplotlib line keywords."""

    time: np.ndarray
    values: np.ndarray
    label: str
    style: dict | None = None


class _Panel(NamedTuple):
    """One axis of a figure: y-axis label, its traces and optional y-limits."""

    ylabel: str
    traces: list[_Trace]
    ylim: tuple[float, float] | None = None


def tangential_force_magnitude(contact_force: np.ndarray, normal_force: np.ndarray) -> np.ndarray:
    """|F_t| per sample from the Cartesian contact force F (N, 2) and its normal component lambda (N,) or (N, 1).

    F_t is orthogonal to the surface normal, so |F|^2 = lambda^2 + |F_t|^2.
    """
    force = np.asarray(contact_force, dtype=float)
    normal = np.asarray(normal_force, dtype=float).reshape(len(force))
    return np.sqrt(np.maximum(np.sum(force**2, axis=1) - normal**2, 0.0))


def _save_figure(path: Path, title: str, panels: Sequence[_Panel]) -> Path:
    """Draw the panels as vertically stacked axes sharing the time axis, save as PNG and close."""
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8.0, 3.2 + 2.4 * len(panels)), squeeze=False)
    for ax, panel in zip(axes[:, 0], panels, strict=True):
        for trace in panel.traces:
            ax.plot(trace.time, trace.values, label=trace.label, **(trace.style or {}))
        if panel.ylim is not None:
            ax.set_ylim(panel.ylim)
        ax.set_ylabel(panel.ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _true_value_traces(
    time: np.ndarray, estimates: np.ndarray, names: Sequence[str], true_values: Sequence[float] | None
) -> list[_Trace]:
    """Estimate column i (name with a hat) in colour C{i}, its true value (if given) dashed in the same colour."""
    traces = [_Trace(time, estimates[:, i], rf"$\hat{name}$", {"color": f"C{i}"}) for i, name in enumerate(names)]
    if true_values is not None:
        ends = time[[0, -1]]
        traces += [
            _Trace(ends, np.full(2, value), f"${name}$ true = {value:g}", {"color": f"C{i}", "linestyle": "--"})
            for i, (name, value) in enumerate(zip(names, true_values, strict=True))
        ]
    return traces


def plot_run(
    series: Series,
    out_dir: Path,
    title: str,
    true_parameters: Sequence[float] | None = None,
    true_friction: Sequence[float] | None = None,
) -> list[Path]:
    """Write the single-run figures (the paper's Figs. 2-9) as PNGs into out_dir and return their paths in order."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = series["time"]
    n_parameters = series["parameter_estimate"].shape[1]
    figures = {
        "fig02_motion.png": (
            "Fig. 2: position coordinate $r_p$",
            [
                _Panel(
                    "position (m)",
                    [
                        _Trace(t, series["motion"][:, 0], "$r_p$"),
                        _Trace(t, series["motion_reference"][:, 0], "$r_{pd}$", {"linestyle": "--"}),
                    ],
                )
            ],
        ),
        "fig03_motion_error.png": (
            "Fig. 3: position tracking error $e_p$",
            [_Panel("$e_p$ (mm)", [_Trace(t, 1e3 * series["motion_error"][:, 0], "$e_p$")])],
        ),
        "fig04_forces.png": (
            "Fig. 4: interaction forces",
            [
                _Panel(
                    "force (N)",
                    [
                        _Trace(t, series["normal_force"][:, 0], r"normal force $\lambda$"),
                        _Trace(t, series["normal_force_reference"][:, 0], r"$\lambda_d$", {"linestyle": "--"}),
                        _Trace(
                            t,
                            tangential_force_magnitude(series["contact_force"], series["normal_force"]),
                            "friction force $|F_t|$",
                        ),
                    ],
                )
            ],
        ),
        "fig05_force_error.png": (
            "Fig. 5: force tracking error $e_f$",
            [_Panel("$e_f$ (N)", [_Trace(t, series["force_error"][:, 0], "$e_f$")])],
        ),
        "fig06_parameter_estimates.png": (
            r"Fig. 6: estimated robot parameters $\hat\beta$",
            [
                _Panel(
                    r"$\hat\beta$ (kg m$^2$)",
                    _true_value_traces(
                        t,
                        series["parameter_estimate"],
                        [rf"\beta_{i + 1}" for i in range(n_parameters)],
                        true_parameters,
                    ),
                )
            ],
        ),
        "fig07_friction_estimate.png": (
            r"Fig. 7: estimated surface friction coefficient $\hat\mu$",
            [
                _Panel(
                    r"$\hat\mu$ (-)",
                    _true_value_traces(t, series["friction_estimate"], [r"\mu"], true_friction),
                )
            ],
        ),
        "fig08_sliding_vector.png": (
            "Fig. 8: tracking error $s$",
            [
                _Panel("$s_f$ (m/s)", [_Trace(t, series["sliding_vector"][:, 0], "$s_f$")]),
                _Panel("$s_p$ (m/s)", [_Trace(t, series["sliding_vector"][:, 1], "$s_p$", {"color": "C1"})]),
            ],
        ),
        "fig09_torque.png": (
            "Fig. 9: joint torque",
            [
                _Panel(
                    "torque (N m)",
                    [_Trace(t, series["torque"][:, 0], r"$\tau_1$"), _Trace(t, series["torque"][:, 1], r"$\tau_2$")],
                )
            ],
        ),
    }
    return [_save_figure(out_dir / name, f"{title}\n{caption}", panels) for name, (caption, panels) in figures.items()]


#: per compared quantity: (series key, column, y-axis label, scale to the plotted unit) of each stacked panel
_QUANTITIES = {
    "motion_error": (("motion_error", 0, "$e_p$ (mm)", 1e3),),
    "force_error": (("force_error", 0, "$e_f$ (N)", 1.0),),
    "sliding_vector": (("sliding_vector", 0, "$s_f$ (m/s)", 1.0), ("sliding_vector", 1, "$s_p$ (m/s)", 1.0)),
}

_ADAPTATION = (("baseline", "adaptive"), ("no_adaptation", "no adaptation"))
_KF = (("kf_0", "$K_f$ = 0"), ("baseline", "$K_f$ = 0.02"), ("kf_0p04", "$K_f$ = 0.04"))
_GF = (("baseline", "$G_f$ = 0"), ("gf_0p5", "$G_f$ = 0.5"), ("gf_1", "$G_f$ = 1"))

#: file name -> (caption, compared quantity, (scenario name, legend label) of each run)
_COMPARISONS = {
    "fig03_motion_error_adaptation.png": ("Fig. 3: position tracking error $e_p$", "motion_error", _ADAPTATION),
    "fig05_force_error_adaptation.png": ("Fig. 5: force tracking error $e_f$", "force_error", _ADAPTATION),
    "fig08_sliding_vector_adaptation.png": ("Fig. 8: tracking error $s$", "sliding_vector", _ADAPTATION),
    "fig10_motion_error_kf.png": ("Fig. 10: position tracking error $e_p$, varying $K_f$", "motion_error", _KF),
    "fig11_force_error_kf.png": ("Fig. 11: force tracking error $e_f$, varying $K_f$", "force_error", _KF),
    "fig12_motion_error_gf.png": ("Fig. 12: position tracking error $e_p$, varying $G_f$", "motion_error", _GF),
    "fig13_force_error_gf.png": ("Fig. 13: force tracking error $e_f$, varying $G_f$", "force_error", _GF),
}


def _ended_early(runs: Sequence[Series]) -> list[bool]:
    """Whether each run ends more than one sample period before the longest of them."""
    longest = max(runs, key=lambda series: series["time"][-1])["time"]
    period = float(np.median(np.diff(longest))) if len(longest) > 1 else 0.0
    return [series["time"][-1] < longest[-1] - 0.5 * period for series in runs]


def _stable_ylim(curves: Sequence[np.ndarray]) -> tuple[float, float]:
    """y-limits spanning the finite values of the curves, with a relative margin."""
    values = np.concatenate([curve[np.isfinite(curve)] for curve in curves])
    low, high = float(np.min(values)), float(np.max(values))
    margin = _YLIM_MARGIN * (high - low) or _YLIM_MARGIN * max(abs(high), 1.0)
    return low - margin, high + margin


def _comparison_panel(
    runs: Sequence[Series],
    labels: Sequence[str],
    key: str,
    column: int,
    ylabel: str,
    scale: float,
    early: Sequence[bool] | None = None,
    keep_in_view: Sequence[float] = (),
) -> _Panel:
    """One quantity of several runs overlaid; a run that ended early is marked at its last sample and clipped.

    ``early`` says which runs ended early (default: those that end before the longest); the
    clipped y-range still spans ``keep_in_view``.
    """
    curves = [scale * series[key][:, column] for series in runs]
    early = _ended_early(runs) if early is None else list(early)
    stable = [curve for curve, ended in zip(curves, early, strict=True) if not ended]
    ylim = _stable_ylim([*stable, np.asarray(keep_in_view, dtype=float)]) if any(early) and stable else None
    traces = []
    for i, (series, curve, label, ended) in enumerate(zip(runs, curves, labels, early, strict=True)):
        t = series["time"]
        if not ended:
            traces.append(_Trace(t, curve, label, {"color": f"C{i}"}))
            continue
        traces.append(_Trace(t, curve, f"{label} (run ended at t = {t[-1]:.3g} s)", {"color": f"C{i}"}))
        last = curve[-1] if ylim is None else np.clip(curve[-1], *ylim)
        marker = {"color": f"C{i}", "marker": "X", "markersize": 10, "linestyle": "none", "clip_on": False}
        traces.append(_Trace(t[-1:], np.array([last]), "_run end", marker))
    return _Panel(ylabel, traces, ylim)


def plot_comparisons(runs: dict[str, Series], out_dir: Path) -> list[Path]:
    """Write the comparison figures (the paper's Figs. 3, 5, 8 vs no adaptation and Figs. 10-13) into out_dir.

    A figure whose scenarios are not all in ``runs`` is skipped. Returns the written paths in order.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (caption, quantity, members) in _COMPARISONS.items():
        if not all(scenario in runs for scenario, _ in members):
            continue
        compared = [runs[scenario] for scenario, _ in members]
        labels = [label for _, label in members]
        panels = [_comparison_panel(compared, labels, *panel) for panel in _QUANTITIES[quantity]]
        paths.append(_save_figure(out_dir / name, caption, panels))
    return paths


def _with_dashed(panel: _Panel, lines: Sequence[tuple[str, np.ndarray, np.ndarray, str]]) -> _Panel:
    """The panel with dashed lines added, each (colour, time, values, label)."""
    dashed = [_Trace(t, values, label, {"color": colour, "linestyle": "--"}) for colour, t, values, label in lines]
    return panel._replace(traces=panel.traces + dashed)


def _normal_force_panel(runs: Sequence[Series], labels: Sequence[str], early: Sequence[bool]) -> _Panel:
    """lambda of each run, and its lambda_d dashed in the same colour."""
    panel = _comparison_panel(runs, labels, "normal_force", 0, r"$\lambda$ (N)", 1.0, early)
    references = [
        (f"C{i}", series["time"], series["normal_force_reference"][:, 0], rf"{label} $\lambda_d$")
        for i, (series, label) in enumerate(zip(runs, labels, strict=True))
    ]
    return _with_dashed(panel, references)


def _estimate_panel(
    runs: Sequence[Series],
    labels: Sequence[str],
    early: Sequence[bool],
    key: str,
    column: int,
    symbol: str,
    true_values: Sequence[Sequence[float] | None],
) -> _Panel:
    """One estimated element of each run, and the true values (where known) dashed.

    A true value of one run is drawn in its colour; one that several runs share, once in black.
    """
    sharing: dict[float, list[int]] = {}
    for i, true in enumerate(true_values):
        if true is not None:
            sharing.setdefault(float(true[column]), []).append(i)
    panel = _comparison_panel(runs, labels, key, column, rf"$\hat{symbol}$", 1.0, early, list(sharing))
    truths = [
        (
            f"C{members[0]}" if len(members) == 1 else "k",
            np.array([0.0, max(runs[i]["time"][-1] for i in members)]),
            np.full(2, value),
            f"{', '.join(labels[i] for i in members)}: ${symbol}$ = {value:g}",
        )
        for value, members in sharing.items()
    ]
    return _with_dashed(panel, truths)


def plot_overlays(
    runs: dict[str, Series],
    out_dir: Path,
    early: Sequence[bool],
    true_parameters: Sequence[Sequence[float] | None],
    true_friction: Sequence[Sequence[float] | None],
) -> list[Path]:
    """Write figures that overlay any runs, one trace each on its own time axis, into out_dir.

    lambda with lambda_d, e_f, e_p, beta_hat and mu_hat with each run's true values (None where
    unknown) dashed, and the torque. ``early`` marks the runs that ended early (marked and
    clipped as in the paper's comparisons). Returns the written paths in order.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    labels, series = list(runs), list(runs.values())

    def panels(key: str, ylabel: str, scale: float = 1.0) -> list[_Panel]:
        columns = series[0][key].shape[1]
        return [_comparison_panel(series, labels, key, j, ylabel.format(j + 1), scale, early) for j in range(columns)]

    def estimates(key: str, symbol: str, true_values: Sequence[Sequence[float] | None]) -> list[_Panel]:
        columns = series[0][key].shape[1]
        return [
            _estimate_panel(series, labels, early, key, j, symbol.format(j + 1), true_values) for j in range(columns)
        ]

    figures = {
        "overlay_normal_force.png": (
            r"normal force $\lambda$ and $\lambda_d$",
            [_normal_force_panel(series, labels, early)],
        ),
        "overlay_force_error.png": ("force tracking error $e_f$", panels("force_error", "$e_f$ (N)")),
        "overlay_motion_error.png": ("position tracking error $e_p$", panels("motion_error", "$e_p$ (mm)", 1e3)),
        "overlay_parameter_estimates.png": (
            r"estimated robot parameters $\hat\beta$ (kg m$^2$)",
            estimates("parameter_estimate", r"\beta_{}", true_parameters),
        ),
        "overlay_friction_estimate.png": (
            r"estimated surface friction coefficient $\hat\mu$",
            estimates("friction_estimate", r"\mu", true_friction),
        ),
        "overlay_torque.png": ("joint torque", panels("torque", r"$\tau_{}$ (N m)")),
    }
    return [_save_figure(out_dir / name, caption, stacked) for name, (caption, stacked) in figures.items()]
