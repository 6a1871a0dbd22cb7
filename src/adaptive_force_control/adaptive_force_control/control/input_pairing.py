"""The timing rule: which joint state to compute, with which wrench and which reference.

One rule for every driver, ROS-free (the controller node only wraps it):
  - a sample is computed when a joint state arrives, for the newest state only: a state
    waits until its inputs are there or a newer state replaces it (then it is counted as
    skipped, with the reason); a backlog is never worked through;
  - with the newest wrench whose stamp lies within ``wrench_skew`` of the state's stamp,
    before or after it (lockstep: equal stamps; any skew below T pairs exactly there);
  - with the reference sampled at the state's stamp (``ReferenceBuffer``);
  - the interval since the previous computed sample, clipped to ``max_interval``, is what
    the controller integrates (18), (23)-(24) over.
States stamped at or before the last computed one are stale: counted, never computed.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field, fields
from enum import IntEnum
from typing import Any, Generic, TypeVar

import numpy as np

from adaptive_force_control.series_statistics import spread
from adaptive_force_control.trajectories.reference_trajectory import NS, ReferenceBuffer, SampledTrajectory
from adaptive_force_control.trajectories.trajectory import Reference

State = TypeVar("State")
Wrench = TypeVar("Wrench")


class Level(IntEnum):
    """Health levels, numbered as diagnostic_msgs/DiagnosticStatus numbers them."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(slots=True)
class PairedSample(Generic[State, Wrench]):
    """What to compute: a state with its wrench and reference, and the interval to integrate."""

    stamp_ns: int
    state: State
    wrench: Wrench
    wrench_stamp_ns: int
    reference: Reference
    interval: float | None  # s since the previous computed sample (clipped); None for the first


@dataclass
class PairingCounts:
    """Inputs received and what became of the joint states, since start."""

    states: int = 0
    computed: int = 0
    no_wrench: int = 0  # replaced before a wrench within the skew was there
    no_reference: int = 0  # replaced while no reference covered its stamp
    superseded: int = 0  # replaced although paired (not computed in time)
    stale: int = 0  # stamped at or before the last computed state
    answered_unpaired: int = 0  # taken unpaired (answered by the caller's safe state)
    wrenches: int = 0
    references: int = 0
    intervals_clipped: int = 0

    def minus(self, other: PairingCounts) -> PairingCounts:
        return PairingCounts(**{f.name: getattr(self, f.name) - getattr(other, f.name) for f in fields(self)})


@dataclass(frozen=True)
class Health:
    """One report: a level, a sentence saying why, and the figures behind it."""

    level: Level
    message: str
    values: dict[str, Any] = field(default_factory=dict)


class InputPairing(Generic[State, Wrench]):
    """Stamped inputs in, ``PairedSample`` out; counts and health for diagnostics."""

    def __init__(
        self,
        wrench_skew: float,
        max_interval: float,
        input_names: tuple[str, str, str] = ("joint state", "wrench", "reference"),
        wrench_buffer: int = 64,
    ):
        if wrench_skew < 0.0 or max_interval <= 0.0:
            raise ValueError(f"need wrench_skew >= 0 and max_interval > 0, got {wrench_skew}, {max_interval}")
        self.skew_ns = round(wrench_skew * NS)
        self.max_interval = float(max_interval)
        self.state_name, self.wrench_name, self.reference_name = input_names
        self.wrench_buffer = wrench_buffer
        self.references = ReferenceBuffer()
        self.counts = PairingCounts()
        self._pending: tuple[int, State] | None = None
        self._wrench_stamps: list[int] = []
        self._wrenches: list[Wrench] = []
        self.newest_state_ns: int | None = None
        self.newest_wrench_ns: int | None = None
        self.last_computed_ns: int | None = None
        self._reported = PairingCounts()
        self._window_skews: list[int] = []
        self._window_intervals: list[float] = []

    # ------------------------------------------------------------------ inputs
    def add_state(self, stamp_ns: int, state: State) -> None:
        self.counts.states += 1
        if self.last_computed_ns is not None and stamp_ns <= self.last_computed_ns:
            self.counts.stale += 1
            return
        if self._pending is not None:
            if stamp_ns <= self._pending[0]:
                self.counts.stale += 1
                return
            self._count_replaced(self._pending[0])
        self._pending = (stamp_ns, state)
        self.newest_state_ns = stamp_ns

    def add_wrench(self, stamp_ns: int, wrench: Wrench) -> None:
        self.counts.wrenches += 1
        i = bisect.bisect_left(self._wrench_stamps, stamp_ns)
        if i < len(self._wrench_stamps) and self._wrench_stamps[i] == stamp_ns:
            self._wrenches[i] = wrench
        else:
            self._wrench_stamps.insert(i, stamp_ns)
            self._wrenches.insert(i, wrench)
        if len(self._wrench_stamps) > self.wrench_buffer:
            del self._wrench_stamps[0], self._wrenches[0]
        self.newest_wrench_ns = self._wrench_stamps[-1]

    def add_reference(self, trajectory: SampledTrajectory) -> None:
        self.counts.references += 1
        self.references.add(trajectory)

    # ------------------------------------------------------------------ the rule
    def pending_stamp(self) -> int | None:
        return None if self._pending is None else self._pending[0]

    def take_pending(self) -> tuple[int, State] | None:
        """The pending state, taken without its inputs (the caller answers it otherwise): it is then
        the last computed one, so it is never computed again."""
        if self._pending is None:
            return None
        taken, self._pending = self._pending, None
        self.last_computed_ns = taken[0]
        self.counts.answered_unpaired += 1
        return taken

    def next_sample(self) -> PairedSample[State, Wrench] | None:
        """The pending state with its inputs, once they are all here (it is then no longer pending)."""
        if self._pending is None:
            return None
        stamp_ns, state = self._pending
        index = self._wrench_for(stamp_ns)
        if index is None:
            return None
        reference = self.references.sample(stamp_ns)
        if reference is None:
            return None
        interval = None
        if self.last_computed_ns is not None:
            interval = (stamp_ns - self.last_computed_ns) / NS
            self._window_intervals.append(interval)
            if interval > self.max_interval:
                interval = self.max_interval
                self.counts.intervals_clipped += 1
        wrench_stamp = self._wrench_stamps[index]
        sample = PairedSample(stamp_ns, state, self._wrenches[index], wrench_stamp, reference, interval)
        self._pending = None
        self.last_computed_ns = stamp_ns
        self.counts.computed += 1
        self._window_skews.append(stamp_ns - wrench_stamp)
        self._forget_wrenches_before(stamp_ns - self.skew_ns)
        return sample

    def _wrench_for(self, stamp_ns: int) -> int | None:
        """Index of the newest wrench stamped within the skew of ``stamp_ns``."""
        i = bisect.bisect_right(self._wrench_stamps, stamp_ns + self.skew_ns) - 1
        if i >= 0 and self._wrench_stamps[i] >= stamp_ns - self.skew_ns:
            return i
        return None

    def _forget_wrenches_before(self, stamp_ns: int) -> None:
        """Wrenches no newer state can use."""
        keep = bisect.bisect_left(self._wrench_stamps, stamp_ns)
        del self._wrench_stamps[:keep], self._wrenches[:keep]

    def _count_replaced(self, stamp_ns: int) -> None:
        if self._wrench_for(stamp_ns) is None:
            self.counts.no_wrench += 1
        elif self.references.sample(stamp_ns) is None:
            self.counts.no_reference += 1
        else:
            self.counts.superseded += 1

    # ------------------------------------------------------------------ health
    def missing_inputs(self) -> list[str]:
        """Why the pending state (or, without one, the newest state) cannot be computed."""
        stamp = self.pending_stamp()
        if stamp is None:
            return []
        reasons = []
        if self._wrench_for(stamp) is None:
            newest = self.newest_wrench_ns
            where = (
                "none received"
                if newest is None
                else f"the newest is stamped {(newest - stamp) / NS * 1e3:+.1f} ms from the state"
            )
            reasons.append(f"no {self.wrench_name} within {self.skew_ns / 1e6:g} ms of the state's stamp ({where})")
        if self.references.sample(stamp) is None:
            end = self.references.end_ns()
            if end is None:
                where = "none received"
            elif stamp > end:
                where = f"it ends {(stamp - end) / NS:.3f} s before the state"
            else:
                where = f"it starts {(self.references.trajectories[0].first_ns - stamp) / NS:.3f} s after the state"
            reasons.append(f"no {self.reference_name} at the state's stamp ({where})")
        return reasons

    def health(self, now_ns: int | None, blocked_by: str | None = None) -> Health:
        """A report over the window since the previous call; ages against ``now_ns`` (None: no clock).

        ``blocked_by``: why the caller does not compute even a paired state (e.g. no command subscriber).
        """
        window = self.counts.minus(self._reported)
        self._reported = PairingCounts(**vars(self.counts))
        unpaired = window.no_wrench + window.no_reference
        values: dict[str, Any] = {**{f"total.{k}": v for k, v in vars(self.counts).items()}}
        values.update({f"window.{k}": v for k, v in vars(window).items()})
        for name, stamp in (("state", self.newest_state_ns), ("wrench", self.newest_wrench_ns)):
            values[f"{name}_age_s"] = None if stamp is None or now_ns is None else (now_ns - stamp) / NS
        end = self.references.end_ns()
        values["reference_horizon_s"] = (
            None if end is None or self.newest_state_ns is None else (end - self.newest_state_ns) / NS
        )
        for name, series in (
            ("wrench_skew_s", np.array(self._window_skews) / NS),
            ("interval_s", np.array(self._window_intervals)),
        ):
            values.update({f"{name}.{stat}": value for stat, value in spread(series).items()})
        self._window_skews.clear()
        self._window_intervals.clear()
        missing = self.missing_inputs()
        if self.counts.states == 0:
            return Health(Level.WARN, f"waiting for the first {self.state_name}", values)
        if window.states == 0:
            return Health(Level.ERROR, f"no {self.state_name} received since the last report", values)
        if window.computed == 0:
            reasons = missing or _replaced_reasons(window, self.wrench_name, self.reference_name)
            if blocked_by:
                reasons = [blocked_by, *reasons]
            return Health(Level.ERROR, f"no sample computed: {'; '.join(reasons)}", values)
        if unpaired or window.stale:
            parts = _replaced_reasons(window, self.wrench_name, self.reference_name)
            if window.stale:
                parts.append(f"{window.stale} stale (stamped at or before the last computed)")
            return Health(
                Level.WARN, f"{window.computed} of {window.states} states computed; {'; '.join(parts)}", values
            )
        return Health(Level.OK, f"{window.computed} of {window.states} states computed", values)


def _replaced_reasons(window: PairingCounts, wrench_name: str, reference_name: str) -> list[str]:
    parts = []
    if window.no_wrench:
        parts.append(f"{window.no_wrench} without a {wrench_name} within the skew")
    if window.no_reference:
        parts.append(f"{window.no_reference} without a {reference_name} at their stamp")
    if window.superseded:
        parts.append(f"{window.superseded} replaced by a newer state before they were computed")
    return parts
