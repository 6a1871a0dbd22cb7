"""The controller's types: its gains, options, inputs, outputs and signals, and Q of (27) for q_sigma_min."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from adaptive_force_control import small_linalg


class FrictionCompensation(StrEnum):
    """How the controller accounts for surface friction (Remark 1)."""

    ESTIMATED = "estimated"  # Case 3: mu_hat adapted by (24)
    KNOWN = "known"  # Case 1: mu_hat held at the known mu
    MEASURED = "measured"  # Case 2: the measured tangential force, law (35)


class SignAtRest(StrEnum):
    """What sgn(dr_p) is when the measured sliding speed is within the deadband."""

    ZERO = "zero"  # sgn(0) = 0: no friction compensation at rest
    HOLD = "hold"  # keep the last sliding direction


@dataclass(frozen=True)
class ControllerGains:
    """Diagonal gains of (18)-(24), each given by its diagonal."""

    force_gain: np.ndarray  # K_f (m), weighing of the force integral in s
    force_feedback_gain: np.ndarray  # G_f (m), proportional force feedback
    motion_error_gain: np.ndarray  # D (n - m) in s_p = de_p + D e_p
    position_gain: np.ndarray  # K_p (n - m), K_bar_p = [0; K_p]
    tracking_gain: np.ndarray  # K_s (n)
    parameter_adaptation_gain: np.ndarray  # Gamma_beta (k)
    friction_adaptation_gain: np.ndarray  # Gamma_mu (m)


@dataclass(slots=True)
class ControllerSignals:
    """The controller's internal state at one sample, for logging.

    The arrays are the controller's own for this sample, never changed afterwards (the next
    sample makes new ones): read them, copy them to keep changing them.
    """

    normal_force: np.ndarray  # lambda, from the measured force
    constraint: np.ndarray  # r_f: 0 on the surface
    force_error: np.ndarray  # e_f = lambda - lambda_d
    force_error_integral: np.ndarray  # int e_f
    motion: np.ndarray  # r_p
    motion_velocity: np.ndarray  # dr_p/dt
    motion_error: np.ndarray  # e_p = r_p - r_pd
    motion_error_rate: np.ndarray  # de_p/dt
    sliding_vector: np.ndarray  # s of (18)
    parameter_estimate: np.ndarray  # beta_hat used for this sample's torque
    friction_estimate: np.ndarray  # mu_hat used for this sample's torque
    slip: np.ndarray  # sgn(dr_p) used in Y_mu
    task_torque: np.ndarray  # T_r of (22)
    #: what q_sigma_min is computed from, when it is asked for: model, q, J_q^-1 (flat), beta_hat, K_f, G_f
    inertia_diagnostic: tuple

    @property
    def q_sigma_min(self) -> float:
        """Smallest singular value of Q (27), evaluated with the estimates (computed on each access)."""
        model, q, jq_inv_flat, parameter_estimate, force_gain, force_feedback_gain = self.inertia_diagnostic
        n = len(q)
        jq_inv = jq_inv_flat.reshape(n, n)
        inertia_estimate = jq_inv.T @ model.inertia(q, parameter_estimate) @ jq_inv
        zero_friction_error = np.zeros((n, len(force_gain)))
        return small_linalg.smallest_singular_value(
            q_matrix(inertia_estimate, inertia_estimate, zero_friction_error, force_gain, force_feedback_gain)
        )


@dataclass(slots=True)
class ControlOutput:
    torque: np.ndarray  # joint torque tau = J_q^T T_r
    signals: ControllerSignals


@dataclass(slots=True)
class Measurement:
    """Controller input at one sample."""

    position: np.ndarray  # q
    velocity: np.ndarray  # dq/dt
    contact_force: np.ndarray  # F: Cartesian force exerted by the robot on the surface


def q_matrix(
    inertia_true: np.ndarray,
    inertia_estimate: np.ndarray,
    friction_error: np.ndarray,
    force_gain: np.ndarray,
    force_feedback_gain: np.ndarray,
) -> np.ndarray:
    """Q of (27), with B_tilde = B(mu_hat) - B(mu) and M(r) true / estimated.

    Q = I + G_f - B~_1 + M_12 M_22^-1 B~_2 - M_12 M_22^-1 M^_21 K_f, from the Schur
    complement of A in (26)-(27) (derived here; the OCR'd paper lost some signs).
    """
    m = len(force_gain)
    coupling = inertia_true[:m, m:] @ small_linalg.inverse(inertia_true[m:, m:])
    return (
        np.diag(1.0 + force_feedback_gain)
        - friction_error[:m]
        + coupling @ friction_error[m:]
        - coupling @ inertia_estimate[m:, :m] * force_gain
    )
