"""A first-order low-pass filter for the measured contact force, discretised on each interval.

The continuous filter dy/dt = w_c (u - y), w_c = 2 pi f_c, held over the interval T_k
before each new sample u_k, gives exactly

    y_k = y_{k-1} + a_k (u_k - y_{k-1}),    a_k = 1 - exp(-w_c T_k),

so a step reaches 1 - exp(-w_c t) at the sample times, the DC gain is 1, and at a fixed
interval T the gain at frequency f is a / |1 - (1 - a) exp(-j 2 pi f T)|. The first sample
initialises the output (no start-up transient).
"""

from __future__ import annotations

import math

import numpy as np


class FirstOrderLowPass:
    """y_k = y_{k-1} + (1 - exp(-2 pi f_c T_k)) (u_k - y_{k-1}), y_0 = u_0."""

    def __init__(self, cutoff_hz: float):
        if not cutoff_hz > 0.0:
            raise ValueError(f"the cutoff frequency must be positive (Hz), got {cutoff_hz}")
        self.angular_cutoff = 2.0 * math.pi * cutoff_hz
        self.output: np.ndarray | None = None

    def gain_per_interval(self, interval: float) -> float:
        """a_k of the update over ``interval`` (s)."""
        return -math.expm1(-self.angular_cutoff * interval)

    def filter(self, value: np.ndarray, interval: float) -> np.ndarray:
        """The filtered value after the new sample ``value``, ``interval`` s after the previous one."""
        value = np.asarray(value, dtype=float)
        if self.output is None:
            self.output = value.copy()
        else:
            self.output = self.output + self.gain_per_interval(interval) * (value - self.output)
        return self.output.copy()
