"""Where each quantity sits in the flat arrays the controller's step kernels (control.step_kernels) share.

gains    [K_f (m), G_f (m), D (p), K_p (p), K_s (n), Gamma_beta (k), Gamma_mu (m)]
settings [friction mode, adaptation, hold the slip at rest, slip deadband, min singular value, beta_E (k)]
bounds   [beta lower (k), beta upper (k), mu lower (m), mu upper (m)]
memory   [int e_f (m), beta_hat (k), mu_hat (m), pending e_f (m), beta rate (k), mu rate (m),
          last slip (p), flags: rates pending, beta rate pending, mu rate pending, frozen]
counts   [projection moves of beta_hat (k), of mu_hat (m)] (int64)
output   step_kernels.OUTPUT_SIZES, one fresh array per sample
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive_force_control.control import step_kernels
from adaptive_force_control.control.controller_types import OUTPUT_NAMES, ControllerGains, FrictionCompensation
from adaptive_force_control.control.estimates import EstimateBounds
from adaptive_force_control.control.step_kernels import MEMORY_FLAGS, OUTPUT_SIZES


@dataclass(frozen=True)
class StepLayout:
    """The layout for n joints, m constraints and k parameters."""

    n: int
    m: int
    k: int

    @property
    def p(self) -> int:
        """n - m motion coordinates."""
        return self.n - self.m

    def output_slices(self) -> dict[str, slice]:
        """Each output entry's place in the output array."""
        sizes = {"n": self.n, "m": self.m, "p": self.p, "k": self.k, "nn": self.n * self.n, "1": 1}
        slices, at = {}, 0
        for name, size in zip(OUTPUT_NAMES, OUTPUT_SIZES, strict=True):
            slices[name] = slice(at, at + sizes[size])
            at += sizes[size]
        return slices

    def memory_slices(self) -> dict[str, slice]:
        """Each state entry's place in the memory array."""
        m, k, p = self.m, self.k, self.p
        names_sizes = (
            ("force_error_integral", m),
            ("parameter_estimate", k),
            ("friction_estimate", m),
            ("pending_force_error", m),
            ("pending_beta_rate", k),
            ("pending_mu_rate", m),
            ("last_slip", p),
            ("flags", MEMORY_FLAGS),
        )
        slices, at = {}, 0
        for name, size in names_sizes:
            slices[name] = slice(at, at + size)
            at += size
        return slices

    def memory(self, parameter_estimate: np.ndarray, friction_estimate: np.ndarray) -> np.ndarray:
        """A fresh memory array: zero integral, no pending rates, not frozen."""
        memory = np.zeros(4 * self.m + 2 * self.k + self.p + MEMORY_FLAGS)
        slices = self.memory_slices()
        memory[slices["parameter_estimate"]] = parameter_estimate
        memory[slices["friction_estimate"]] = friction_estimate
        return memory


#: index of each flag within the memory's flags
RATES_PENDING, BETA_RATE_PENDING, MU_RATE_PENDING, FROZEN = range(MEMORY_FLAGS)


#: FrictionCompensation as the step kernels encode it
FRICTION_MODES = {
    FrictionCompensation.ESTIMATED: step_kernels.ESTIMATED,
    FrictionCompensation.KNOWN: step_kernels.KNOWN,
    FrictionCompensation.MEASURED: step_kernels.MEASURED,
}


def packed_gains(gains: ControllerGains) -> np.ndarray:
    """The gains array."""
    parts = (
        gains.force_gain,
        gains.force_feedback_gain,
        gains.motion_error_gain,
        gains.position_gain,
        gains.tracking_gain,
        gains.parameter_adaptation_gain,
        gains.friction_adaptation_gain,
    )
    return np.concatenate([np.asarray(part, dtype=np.float64) for part in parts])


def packed_settings(
    friction_compensation: FrictionCompensation,
    adaptation: bool,
    hold_slip: bool,
    slip_deadband: float,
    min_singular_value: float,
    estimated_parameters: np.ndarray,
) -> np.ndarray:
    """The settings array."""
    head = [float(FRICTION_MODES[friction_compensation]), float(adaptation), float(hold_slip)]
    head += [slip_deadband, min_singular_value]
    return np.concatenate([head, np.asarray(estimated_parameters, dtype=np.float64)])


def packed_bounds(parameter_bounds: EstimateBounds, friction_bounds: EstimateBounds) -> np.ndarray:
    """The bounds array."""
    parts = (parameter_bounds.lower, parameter_bounds.upper, friction_bounds.lower, friction_bounds.upper)
    return np.concatenate([np.asarray(part, dtype=np.float64) for part in parts])
