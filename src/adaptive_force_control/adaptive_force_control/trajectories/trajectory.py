"""Desired motion r_pd(t) and normal force lambda_d(t), with analytic derivatives.

Each coordinate is a sum of harmonics, offset + sum_i a_i cos(w_i t + phi_i); the paper's
trajectories of Section 4 are of this form:
r_pd = -(R pi/6)(1 + cos(0.5 pi t)) and f_nd = -15 + 5 cos(pi t).
The sums are compiled (``harmonics_at``): one call evaluates every coordinate of a reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from adaptive_force_control.compiled import kernel


@kernel
def harmonics_at(
    t: float,
    order: int,
    offsets: np.ndarray,
    counts: np.ndarray,
    amplitudes: np.ndarray,
    frequencies: np.ndarray,
    phases: np.ndarray,
) -> np.ndarray:
    """Value and the first ``order`` time derivatives at t of several sums of harmonics, shape
    (order + 1, coordinates): coordinate j is offsets[j] plus the next counts[j] harmonics of the
    amplitudes, frequencies and phases (all coordinates' harmonics one after the other). The counts are
    whole numbers in a float64 array: one argument type for every trajectory."""
    out = np.zeros((order + 1, offsets.shape[0]))
    at = 0
    for j in range(offsets.shape[0]):
        out[0, j] = offsets[j]
        count = int(counts[j])
        for i in range(at, at + count):
            angle = frequencies[i] * t + phases[i]
            c, s = math.cos(angle), math.sin(angle)
            # d^k/dt^k cos(wt + phi) cycles through cos, -sin, -cos, sin with a factor w^k.
            scale = amplitudes[i]
            for k in range(order + 1):
                phase = k % 4
                cycle = c if phase == 0 else (-s if phase == 1 else (-c if phase == 2 else s))
                out[k, j] += scale * cycle
                scale *= frequencies[i]
        at += count
    return out


def _packed(harmonics: tuple[Harmonics, ...]) -> tuple:
    """harmonics_at's arguments after ``order`` for these sums, one coordinate each."""
    return (
        np.array([h.offset for h in harmonics], dtype=np.float64),
        np.array([len(h.amplitudes) for h in harmonics], dtype=np.float64),
        np.array([a for h in harmonics for a in h.amplitudes], dtype=np.float64),
        np.array([w for h in harmonics for w in h.frequencies], dtype=np.float64),
        np.array([phi for h in harmonics for phi in h.phases], dtype=np.float64),
    )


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
        return harmonics_at(float(t), int(order), *_packed((self,)))[:, 0].tolist()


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

    @cached_property
    def _motion_sums(self) -> tuple:
        return _packed(self.motion)

    @cached_property
    def _force_sums(self) -> tuple:
        return _packed(self.force)

    def at(self, t: float) -> Reference:
        position, velocity, acceleration = harmonics_at(float(t), 2, *self._motion_sums)
        force = harmonics_at(float(t), 0, *self._force_sums)[0]
        return Reference(t, position, velocity, acceleration, force)
