"""What the control loop reports for each computed sample, defined once.

The controller node publishes two stamped, element-named vectors per computed sample:
~/signals (the law's internal state, the reference it was given, the contact force and the
commanded torque) and ~/estimates (beta_hat, then mu_hat). A run's time series (the
in-process runner's, and a bag's as the analysis reads it back) are cut from these same
vectors by ``run_series``, so that both runners describe a run in the same columns.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from adaptive_force_control.control.controller import ControllerSignals
from adaptive_force_control.control.controller_types import OUTPUT_NAMES
from adaptive_force_control.trajectories.trajectory import Reference

#: entries of F of (3): the Cartesian force (x, y planar; x, y, z spatial), then the parts dual to the
#: tool's roll, pitch and yaw coordinates
CONTACT_FORCE_AXES = ("x", "y", "z", "roll", "pitch", "yaw")

#: the vector series of ~/signals in order, each with what its elements are named after:
#: the constraint coordinates r_f, the motion coordinates r_p, all task coordinates r, the
#: contact force's axes, or the joints
SIGNAL_SERIES: tuple[tuple[str, str], ...] = (
    ("normal_force", "constraints"),
    ("normal_force_reference", "constraints"),
    ("force_error", "constraints"),
    ("force_error_integral", "constraints"),
    ("motion", "motions"),
    ("motion_velocity", "motions"),
    ("motion_reference", "motions"),
    ("motion_velocity_reference", "motions"),
    ("motion_error", "motions"),
    ("motion_error_rate", "motions"),
    ("sliding_vector", "task"),
    ("task_torque", "task"),
    ("slip", "motions"),
    ("contact_force", "axes"),
    ("torque", "joints"),
)
#: the scalars that end ~/signals: Q's (27) smallest singular value, and whether the law is in control
SIGNAL_SCALARS = ("q_sigma_min", "controlling")

#: a run's time series in column order: the time, the joint state the sample was computed from,
#: series of ~/signals, and the estimates of ~/estimates
RUN_SERIES = (
    "time",
    "q",
    "qd",
    "torque",
    "motion",
    "motion_velocity",
    "motion_reference",
    "motion_velocity_reference",
    "normal_force",
    "normal_force_reference",
    "contact_force",
    "motion_error",
    "force_error",
    "sliding_vector",
    "parameter_estimate",
    "friction_estimate",
    "q_sigma_min",
)
#: the run series that cost an evaluation of their own at every sample (M(r) and Q of (27)):
#: left out where no metric needs them (a sweep)
DIAGNOSTIC_SERIES = ("q_sigma_min",)


def signal_names(joints: Sequence[str], constraints: Sequence[str], motions: Sequence[str]) -> list[str]:
    """Element names of the ~/signals vector, in order: ``series.element``, then the scalars."""
    elements = {
        "constraints": list(constraints),
        "motions": list(motions),
        "task": [*constraints, *motions],
        "axes": list(CONTACT_FORCE_AXES[: len(constraints) + len(motions)]),
        "joints": list(joints),
    }
    names = [f"{series}.{element}" for series, kind in SIGNAL_SERIES for element in elements[kind]]
    return [*names, *SIGNAL_SCALARS]


def estimate_names(parameter_count: int, constraints: Sequence[str]) -> list[str]:
    """Element names of the ~/estimates vector: beta_1 .. beta_k, then mu per constraint."""
    return [*(f"beta_{i + 1}" for i in range(parameter_count)), *(f"mu.{c}" for c in constraints)]


#: the parts of ~/signals that are not the controller's output array, in the order SignalVector appends them
#: to it, each with its size: "m" constraints, "p" motion coordinates, "n" task coordinates or joints, "1" a scalar
APPENDED_PARTS = (
    ("normal_force_reference", "m"),
    ("motion_reference", "p"),
    ("motion_velocity_reference", "p"),
    ("contact_force", "n"),
    ("torque", "n"),
    ("q_sigma_min", "1"),
    ("controlling", "1"),
)


class SignalVector:
    """The ~/signals vector of a computed sample in the order of signal_names, in one gather: the
    controller's output array (its entries' places: ``output_slices``, in OUTPUT_NAMES order) with the
    APPENDED_PARTS after it, indexed by positions worked out once."""

    def __init__(self, output_slices: tuple[slice, ...], constraints: int, motions: int):
        self.output_slices = output_slices
        sizes = {"m": constraints, "p": motions, "n": constraints + motions, "1": 1}
        places, at = {}, output_slices[-1].stop
        for name, size in APPENDED_PARTS:
            places[name] = slice(at, at + sizes[size])
            at += sizes[size]
        self.size = at
        for series, _ in SIGNAL_SERIES:
            if series not in places:  # the law's own entries (its torque is not: ~/signals has the commanded one)
                places[series] = output_slices[OUTPUT_NAMES.index(series)]
        order = [*(series for series, _ in SIGNAL_SERIES), *SIGNAL_SCALARS]
        self.index = np.concatenate([np.arange(places[name].start, places[name].stop) for name in order])

    def values(
        self,
        signals: ControllerSignals,
        reference: Reference,
        contact_force: np.ndarray,
        torque: np.ndarray,
        controlling: bool,
        diagnostics: bool = True,
    ) -> list[float]:
        """The vector (torque: what was commanded); without ``diagnostics`` q_sigma_min is not evaluated (NaN)."""
        scalars = (signals.q_sigma_min if diagnostics else np.nan, 1.0 if controlling else 0.0)
        parts = (
            signals.values,
            reference.normal_force,
            reference.motion,
            reference.motion_velocity,
            contact_force,
            torque,
            scalars,
        )
        gathered = np.concatenate(parts, dtype=np.float64)
        if gathered.shape[0] != self.size:
            raise ValueError(f"the ~/signals parts have {gathered.shape[0]} entries, expected {self.size}")
        return gathered[self.index].tolist()


def estimate_values(signals: ControllerSignals) -> list[float]:
    """The ~/estimates vector: beta_hat then mu_hat, as used for the sample's torque."""
    return [*signals.parameter_estimate.tolist(), *signals.friction_estimate.tolist()]


def series_columns(names: Sequence[str], series: str) -> list[int]:
    """The positions in a vector named ``names`` of the elements of one series (``series.element``)."""
    prefix = f"{series}."
    return [i for i, name in enumerate(names) if name.startswith(prefix)]


def series_joints(names: Sequence[str]) -> list[str]:
    """The joints of a ~/signals vector, in the order of its torque entries."""
    return [names[i].removeprefix("torque.") for i in series_columns(names, "torque")]


def run_series(
    time: Sequence[float],
    q: Sequence[np.ndarray],
    qd: Sequence[np.ndarray],
    signal_names: Sequence[str],
    signals: Sequence[Sequence[float]],
    estimate_names: Sequence[str],
    estimates: Sequence[Sequence[float]],
    diagnostics: bool = True,
) -> dict[str, np.ndarray]:
    """A run's time series (RUN_SERIES) from its computed samples: one entry per sample of the times,
    the joint states, the ~/signals vectors (named ``signal_names``) and the ~/estimates vectors."""
    samples = len(time)
    joints = len(series_joints(signal_names))
    signals = np.asarray(signals, dtype=float).reshape(samples, len(signal_names))
    estimates = np.asarray(estimates, dtype=float).reshape(samples, len(estimate_names))
    parameter_count = sum(name.startswith("beta_") for name in estimate_names)
    columns = {
        "time": np.asarray(time, dtype=float),
        "q": np.asarray(q, dtype=float).reshape(samples, joints),
        "qd": np.asarray(qd, dtype=float).reshape(samples, joints),
        "parameter_estimate": estimates[:, :parameter_count],
        "friction_estimate": estimates[:, parameter_count:],
        "q_sigma_min": signals[:, list(signal_names).index("q_sigma_min")],
    }
    for series, _ in SIGNAL_SERIES:
        columns[series] = signals[:, series_columns(signal_names, series)]
    return {name: columns[name] for name in RUN_SERIES if diagnostics or name not in DIAGNOSTIC_SERIES}
