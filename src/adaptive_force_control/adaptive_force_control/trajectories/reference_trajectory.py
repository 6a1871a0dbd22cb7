"""The reference as a trajectory over a horizon, sampled at any stamp.

A ``SampledTrajectory`` is what one ``trajectory_msgs/JointTrajectory`` on /reference
carries: knots at absolute times (the header stamp, the motion's start, plus each point's
``time_from_start``), with r_pd, dr_pd/dt, d2r_pd/dt2 and lambda_d at each knot. Between
knots the motion is the quintic that matches position, velocity and acceleration at both
ends (so the three stay consistent: the velocity is the position's derivative), and
lambda_d is linear, as ``joint_trajectory_controller`` interpolates. At a knot the knot's
values come out exactly, which keeps a lockstep run (states stamped on the knots) equal to
the in-process run that evaluates the analytic reference.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from adaptive_force_control.trajectories.trajectory import Reference

NS = 1_000_000_000


class TrajectoryError(ValueError):
    """A trajectory message that cannot be used; the message says why."""


@dataclass(frozen=True)
class SampledTrajectory:
    """Knots at absolute times ``times_ns`` (strictly increasing), one row of each array per knot."""

    start_ns: int  # header stamp: the start of the motion the time_from_start values refer to
    times_ns: tuple[int, ...]
    motion: np.ndarray  # (N, n - m) r_pd
    motion_velocity: np.ndarray  # (N, n - m)
    motion_acceleration: np.ndarray  # (N, n - m)
    normal_force: np.ndarray  # (N, m) lambda_d

    def __post_init__(self) -> None:
        count = len(self.times_ns)
        if count == 0:
            raise TrajectoryError("the trajectory has no point")
        if any(b <= a for a, b in zip(self.times_ns, self.times_ns[1:], strict=False)):
            raise TrajectoryError("time_from_start must increase strictly from point to point")
        for name in ("motion", "motion_velocity", "motion_acceleration", "normal_force"):
            values = getattr(self, name)
            if values.ndim != 2 or values.shape[0] != count:
                raise TrajectoryError(f"{name}: expected one row per point ({count}), got shape {values.shape}")
            if not np.all(np.isfinite(values)):
                raise TrajectoryError(f"{name}: a value is not finite")

    @property
    def first_ns(self) -> int:
        return self.times_ns[0]

    @property
    def last_ns(self) -> int:
        return self.times_ns[-1]

    def covers(self, t_ns: int) -> bool:
        return self.first_ns <= t_ns <= self.last_ns

    def sample(self, t_ns: int) -> Reference | None:
        """The reference at absolute time ``t_ns``, or None outside [first knot, last knot]."""
        if not self.covers(t_ns):
            return None
        i = bisect.bisect_right(self.times_ns, t_ns) - 1
        time = t_ns / NS
        if self.times_ns[i] == t_ns:
            return Reference(
                time,
                self.motion[i].copy(),
                self.motion_velocity[i].copy(),
                self.motion_acceleration[i].copy(),
                self.normal_force[i].copy(),
            )
        h = (self.times_ns[i + 1] - self.times_ns[i]) / NS
        tau = (t_ns - self.times_ns[i]) / NS
        position, velocity, acceleration = quintic_hermite(
            self.motion[i : i + 2], self.motion_velocity[i : i + 2], self.motion_acceleration[i : i + 2], h, tau
        )
        weight = tau / h
        force = (1.0 - weight) * self.normal_force[i] + weight * self.normal_force[i + 1]
        return Reference(time, position, velocity, acceleration, force)


def quintic_hermite(
    position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, h: float, tau: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """p, dp/dt, d2p/dt2 at tau in [0, h] of the quintic through two knots (rows 0 and 1).

    p(tau) = sum_k c_k tau^k with c_0 = p0, c_1 = v0, c_2 = a0 / 2 and c_3..c_5 chosen so
    that p, v and a equal p1, v1, a1 at tau = h.
    """
    p0, p1 = position
    v0, v1 = velocity
    a0, a1 = acceleration
    dp = p1 - p0
    c3 = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h**2) / (2.0 * h**3)
    c4 = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h**2) / (2.0 * h**4)
    c5 = (12.0 * dp - 6.0 * (v1 + v0) * h + (a1 - a0) * h**2) / (2.0 * h**5)
    c2 = 0.5 * a0
    p = p0 + tau * (v0 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5))))
    v = v0 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)))
    a = a0 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5))
    return p, v, a


def sample_on_grid(
    reference_at: Callable[[float], Reference],
    start_ns: int,
    period_ns: int,
    first: int,
    count: int,
    previous: SampledTrajectory | None = None,
) -> SampledTrajectory:
    """Knots start_ns + j period_ns for j = first .. first + count - 1, from an analytic reference.

    Knot j is the analytic reference at t = j T (T = period_ns in seconds) after the start:
    the same number as an in-process run's sample j, and bit-identical in every chunk
    published over the same grid. Knots that ``previous`` (a chunk of the same grid) holds
    are taken from it rather than evaluated again.
    """
    if count < 1:
        raise TrajectoryError(f"a trajectory needs at least one point, got {count}")
    indices = range(first, first + count)
    times = tuple(start_ns + j * period_ns for j in indices)
    period = period_ns / NS
    reused = 0
    if previous is not None and previous.start_ns == start_ns and previous.covers(times[0]):
        offset = bisect.bisect_left(previous.times_ns, times[0])
        reused = min(count, len(previous.times_ns) - offset)
        if previous.times_ns[offset : offset + reused] != times[:reused]:
            reused = 0
    references = [reference_at(j * period) for j in indices[reused:]]

    def column(name: str) -> np.ndarray:
        fresh = [getattr(r, name) for r in references]
        if reused:
            fresh.insert(0, getattr(previous, name)[offset : offset + reused].ravel())
        return np.concatenate(fresh).reshape(count, -1)

    return SampledTrajectory(
        start_ns,
        times,
        column("motion"),
        column("motion_velocity"),
        column("motion_acceleration"),
        column("normal_force"),
    )


class ReferenceBuffer:
    """The trajectories received, newest first; a stamp is sampled on the newest that covers it.

    A new trajectory replaces older ones from its first knot on (as a new goal does in
    joint_trajectory_controller); older ones still serve stamps before that knot.
    """

    def __init__(self, keep: int = 4):
        self.keep = keep
        self.trajectories: list[SampledTrajectory] = []

    def add(self, trajectory: SampledTrajectory) -> None:
        self.trajectories.insert(0, trajectory)
        del self.trajectories[self.keep :]

    def sample(self, t_ns: int) -> Reference | None:
        for trajectory in self.trajectories:
            if trajectory.covers(t_ns):
                return trajectory.sample(t_ns)
        return None

    def end_ns(self) -> int | None:
        """The last knot of the newest trajectory (None before any)."""
        return self.trajectories[0].last_ns if self.trajectories else None
