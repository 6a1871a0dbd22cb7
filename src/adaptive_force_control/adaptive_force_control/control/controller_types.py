"""The controller's types: its gains, options, inputs, outputs and signals, and Q of (27) for q_sigma_min."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from adaptive_force_control.compiled import kernel
from adaptive_force_control.small_linalg import inverse, matmul, matmul_transposed, smallest_singular_value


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


#: the entries of the controller step's output array, in order (control.step_kernels.OUTPUT_SIZES: their sizes)
OUTPUT_NAMES = (
    "torque",
    "normal_force",
    "constraint",
    "force_error",
    "force_error_integral",
    "motion",
    "motion_velocity",
    "motion_error",
    "motion_error_rate",
    "sliding_vector",
    "parameter_estimate",
    "friction_estimate",
    "slip",
    "task_torque",
    "joint_task_jacobian_inv",
    "status",
    "sigma",
)


#: where J_q^-1 (row major) sits among OUTPUT_NAMES
_JOINT_TASK_JACOBIAN_INV = OUTPUT_NAMES.index("joint_task_jacobian_inv")


def _entry(name: str, meaning: str) -> property:
    """A signal: its slice of the sample's output array (a view, taken on access)."""
    index = OUTPUT_NAMES.index(name)
    return property(lambda signals: signals.values[signals.slices[index]], doc=meaning)


class ControllerSignals:
    """The controller's internal state at one sample, for logging.

    Each signal is a view of ``values``, the step kernel's output array of this sample (its
    layout: OUTPUT_NAMES, ``slices``), taken when it is read. The array is the controller's own
    for this sample, never changed afterwards (the next sample makes a new one): read it, copy
    it to keep changing it.
    """

    __slots__ = ("inertia_diagnostic", "slices", "values")

    def __init__(self, values: np.ndarray, slices: tuple[slice, ...], inertia_diagnostic: tuple):
        self.values = values
        self.slices = slices
        #: what q_sigma_min is computed from besides ``values``, when it is asked for: model, q, K_f, G_f
        self.inertia_diagnostic = inertia_diagnostic

    normal_force = _entry("normal_force", "lambda, from the measured force")
    constraint = _entry("constraint", "r_f: 0 on the surface")
    force_error = _entry("force_error", "e_f = lambda - lambda_d")
    force_error_integral = _entry("force_error_integral", "int e_f")
    motion = _entry("motion", "r_p")
    motion_velocity = _entry("motion_velocity", "dr_p/dt")
    motion_error = _entry("motion_error", "e_p = r_p - r_pd")
    motion_error_rate = _entry("motion_error_rate", "de_p/dt")
    sliding_vector = _entry("sliding_vector", "s of (18)")
    parameter_estimate = _entry("parameter_estimate", "beta_hat used for this sample's torque")
    friction_estimate = _entry("friction_estimate", "mu_hat used for this sample's torque")
    slip = _entry("slip", "sgn(dr_p) used in Y_mu")
    task_torque = _entry("task_torque", "T_r of (22)")

    @property
    def q_sigma_min(self) -> float:
        """Smallest singular value of Q (27), evaluated with the estimates (computed on each access)."""
        model, q, force_gain, force_feedback_gain = self.inertia_diagnostic
        inertia = np.asarray(model.inertia(q, self.parameter_estimate), dtype=np.float64)
        at = self.slices[_JOINT_TASK_JACOBIAN_INV].start
        gains = np.asarray(force_gain, dtype=np.float64), np.asarray(force_feedback_gain, dtype=np.float64)
        return estimated_q_sigma_min(inertia, self.values, at, *gains)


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


@kernel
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
    m = force_gain.shape[0]
    coupling = matmul(inertia_true[:m, m:], inverse(np.ascontiguousarray(inertia_true[m:, m:])))
    friction_coupling = matmul(coupling, friction_error[m:])
    inertia_coupling = matmul(coupling, inertia_estimate[m:, :m])
    q = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            identity = 1.0 + force_feedback_gain[i] if i == j else 0.0
            friction = (identity - friction_error[i, j]) + friction_coupling[i, j]
            q[i, j] = friction - inertia_coupling[i, j] * force_gain[j]
    return q


@kernel
def estimated_q_sigma_min(
    inertia: np.ndarray, values: np.ndarray, at: int, force_gain: np.ndarray, force_feedback_gain: np.ndarray
) -> float:
    """sigma_min of Q (27) with M(r) = J_q^-T M(q) J_q^-1 estimated and no friction error (B~ = 0);
    J_q^-1 is read row major from ``values`` at ``at`` (the step's output array)."""
    n = inertia.shape[0]
    jq_inv = np.ascontiguousarray(values[at : at + n * n]).reshape((n, n))
    task_inertia = matmul(matmul_transposed(jq_inv, inertia), jq_inv)
    no_friction_error = np.zeros((n, force_gain.shape[0]))
    return smallest_singular_value(
        q_matrix(task_inertia, task_inertia, no_friction_error, force_gain, force_feedback_gain)
    )
