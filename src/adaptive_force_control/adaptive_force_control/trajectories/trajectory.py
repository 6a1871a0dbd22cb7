"""Desired motion r_pd(t) and normal force lambda_d(t), with analytic derivatives.

Each coordinate is a sum of harmonics, offset + sum_i a_i cos(w_i t + phi_i); the paper's
trajectories of Section 4 are of this form:
r_pd = -(R pi/6)(1 + cos(0.5 pi t)) and f_nd = -15 + 5 cos(pi t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Harmonics:
    """offset + sum_i amplitudes[i] cos(frequencies[i] t + phases[i]); frequencies in rad/s."""

    offset: float
    amplitudes: tuple[float, ...] = ()
    frequencies: tuple[float, ...] = ()
    phases: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not len(self.amplitudes) == len(self.frequencies) == len(self.phases):
            raise ValueError(
                "harmonic trajectory needs as many amplitudes, frequencies and phases; got "
                f"{len(self.amplitudes)}, {len(self.frequencies)}, {len(self.phases)}"
            )

    def derivatives(self, t: float, order: int) -> list[float]:
        """Value and the first ``order`` time derivatives at t."""
        out = [0.0] * (order + 1)
        out[0] = self.offset
        for a, w, phi in zip(self.amplitudes, self.frequencies, self.phases, strict=True):
            angle = w * t + phi
            c, s = math.cos(angle), math.sin(angle)
            # d^k/dt^k cos(wt + phi) cycles through cos, -sin, -cos, sin with a factor w^k.
            cycle = (c, -s, -c, s)
            scale = a
            for k in range(order + 1):
                out[k] += scale * cycle[k % 4]
                scale *= w
        return out


@dataclass(slots=True)
class Reference:
    """The reference at one sample time."""

    time: float
    motion: np.ndarray  # r_pd
    motion_velocity: np.ndarray  # dr_pd/dt
    motion_acceleration: np.ndarray  # d2r_pd/dt2
    normal_force: np.ndarray  # lambda_d


@dataclass(frozen=True)
class TaskTrajectory:
    """One Harmonics per motion coordinate and per constraint."""

    motion: tuple[Harmonics, ...]
    force: tuple[Harmonics, ...]

    def at(self, t: float) -> Reference:
        position, velocity, acceleration = zip(*(h.derivatives(t, 2) for h in self.motion), strict=True)
        force = [h.derivatives(t, 0)[0] for h in self.force]
        return Reference(t, np.array(position), np.array(velocity), np.array(acceleration), np.array(force))
