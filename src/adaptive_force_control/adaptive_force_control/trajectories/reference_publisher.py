"""When the trajectory node publishes which horizon of the reference, ROS-free.

The motion starts ``start_delay`` after the stamp of the first joint state seen, on the
driver's own time base (sim time, wall time or a robot's clock: no /clock needed); before
that the reference holds the motion's initial point (r_pd(0) at rest, lambda_d(0)), so the
controller settles in contact first. Each horizon holds knots every ``point_period`` from
the newest state on, ``points`` of them (points before the start lie at negative times
from it); a new one is due once the newest state is past the middle of the last one, so
the controller always holds at least half a horizon ahead of it. The trajectory node
publishes each horizon as a JointTrajectory; the in-process runner hands the same horizons
to the controller's loop.
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.trajectories.reference_trajectory import SampledTrajectory, sample_on_grid
from adaptive_force_control.trajectories.trajectory import Reference, TaskTrajectory


class ReferencePublisher:
    """The reference's horizons, driven by the stamps of the joint states."""

    def __init__(self, trajectory: TaskTrajectory, point_period_ns: int, points: int, start_delay_ns: int):
        self.trajectory = trajectory
        self.point_period_ns = point_period_ns
        self.points = points
        self.start_delay_ns = start_delay_ns
        self.start_ns: int | None = None  # the motion's start
        self.newest_ns: int | None = None  # the newest joint state's stamp
        self.published_until: int | None = None  # the last knot handed out
        self.last_chunk: SampledTrajectory | None = None  # its knots are reused by the next horizon
        trajectory.at(0.0)  # its kernel loaded (or compiled) now, not at the first horizon

    def observe(self, stamp_ns: int) -> bool:
        """A joint state's stamp; True if it was the first (the motion's start is then set)."""
        first = self.start_ns is None
        if first:
            self.start_ns = stamp_ns + self.start_delay_ns
        if self.newest_ns is None or stamp_ns > self.newest_ns:
            self.newest_ns = stamp_ns
        return first

    def due(self) -> bool:
        """Whether a new horizon is due: none yet, or the newest state is past the middle of the last one."""
        if self.start_ns is None or self.newest_ns is None:
            return False
        if self.published_until is None:
            return True
        return self.newest_ns >= self.published_until - (self.points - 1) // 2 * self.point_period_ns

    def next_horizon(self) -> SampledTrajectory:
        """The horizon from the newest state on (call when ``due``); it is then the last one handed out."""
        first = (self.newest_ns - self.start_ns) // self.point_period_ns
        chunk = sample_on_grid(
            self.reference_at, self.start_ns, self.point_period_ns, first, self.points, self.last_chunk
        )
        self.last_chunk = chunk
        self.published_until = chunk.last_ns
        return chunk

    def reference_at(self, t: float) -> Reference:
        """The trajectory at t after the motion's start; before it, its initial point held at rest."""
        if t >= 0.0:
            return self.trajectory.at(t)
        initial = self.trajectory.at(0.0)
        rest = np.zeros_like(initial.motion_velocity)
        return Reference(t, initial.motion, rest, rest, initial.normal_force)
