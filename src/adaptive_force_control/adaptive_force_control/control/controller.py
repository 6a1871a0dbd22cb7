"""The adaptive motion and force controller: control law (22), adaptation (23)-(24).

Digital implementation, one update per computed sample, over the measured interval
T_k = t_{k+1} - t_k between computed samples (the nominal sample time T when the caller
gives none, as in-process and in lockstep):
  - the force integral in s_f = K_f int e_f of (18) is the integral of the held samples,
    I_{k+1} = I_k + T_k e_f(k), I_0 = 0, so s_f(0) = 0;
  - the torque at sample k uses the estimates of sample k; (23)-(24) are integrated with
    forward Euler, beta_hat_{k+1} = beta_hat_k - T_k Gamma_beta Y_beta^T s_k.
Since T_k is known only when sample k + 1 arrives, the rates of sample k are kept and
integrated at the start of step k + 1: with T_k = T the numbers are those of an update at
the end of step k. A missed sample therefore integrates over 2 T instead of dropping T.
Guarded adaptation: after each Euler step the adapted estimates are projected onto their
configured boxes (the Gamma^-1-weighted projection, for diagonal Gamma the componentwise
clip; infinite bounds leave the paper's gradient law exactly as it is); adaptation can be
frozen and the estimates reset between samples.
K_f never has to be inverted: the only K_f^-1 in the law sits in the known block of
H z_v and multiplies K_f lambda_d, giving (I + G_f) lambda_d. K_f = 0 therefore is the
limit law (38)-(39) (with the friction term B_hat lambda kept when friction is compensated).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from adaptive_force_control import small_linalg
from adaptive_force_control.control.estimates import ESTIMATOR_LAW, EstimateBounds, EstimatorState, project_onto_bounds
from adaptive_force_control.control.force_filter import FirstOrderLowPass
from adaptive_force_control.control.task_space import (
    friction_regressor,
    parameter_regressor,
    slip_direction,
    task_inertia,
    task_kinematics,
)
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface, normal_component
from adaptive_force_control.trajectories.trajectory import Reference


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
    #: what q_sigma_min is computed from, when it is asked for: model, kinematics, beta_hat, K_f, G_f
    inertia_diagnostic: tuple

    @property
    def q_sigma_min(self) -> float:
        """Smallest singular value of Q (27), evaluated with the estimates (computed on each access)."""
        model, kin, parameter_estimate, force_gain, force_feedback_gain = self.inertia_diagnostic
        inertia_estimate = task_inertia(model, kin, parameter_estimate)
        zero_friction_error = np.zeros((len(kin.r), len(force_gain)))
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


class AdaptiveForceMotionController:
    """Law (22) with adaptation (23)-(24) and the variants of Remarks 1-2."""

    def __init__(
        self,
        model: RobotModel,
        surface: ConstraintSurface,
        gains: ControllerGains,
        sample_time: float,
        parameter_estimate: np.ndarray,
        friction_estimate: np.ndarray,
        estimated_parameters: np.ndarray | None = None,
        friction_compensation: FrictionCompensation = FrictionCompensation.ESTIMATED,
        adaptation: bool = True,
        sign_at_rest: SignAtRest = SignAtRest.ZERO,
        slip_deadband: float = 0.0,
        min_singular_value: float = 1e-6,
        parameter_bounds: EstimateBounds | None = None,
        friction_bounds: EstimateBounds | None = None,
        force_filter: FirstOrderLowPass | None = None,
    ):
        """``parameter_bounds``, ``friction_bounds``: boxes for beta_hat and mu_hat (None: no projection)."""
        self.model = model
        self.force_filter = force_filter  # None: the measured contact force is used as it is
        self.surface = surface
        self.gains = gains
        self.sample_time = float(sample_time)
        self.m = surface.constraint_count
        k = model.parameter_count
        self.estimated_parameters = (
            np.ones(k, dtype=bool) if estimated_parameters is None else np.asarray(estimated_parameters, dtype=bool)
        )
        self.friction_compensation = FrictionCompensation(friction_compensation)
        self.adaptation = adaptation
        self.sign_at_rest = SignAtRest(sign_at_rest)
        self.slip_deadband = float(slip_deadband)
        self.min_singular_value = min_singular_value
        self.parameter_estimate = np.asarray(parameter_estimate, dtype=float).copy()
        self.friction_estimate = np.asarray(friction_estimate, dtype=float).copy()
        self._initial_parameter_estimate = self.parameter_estimate.copy()
        self._initial_friction_estimate = self.friction_estimate.copy()
        self.parameter_bounds = parameter_bounds
        self.friction_bounds = friction_bounds
        self._parameter_clip_count = np.zeros(k, dtype=int)
        self._friction_clip_count = np.zeros(self.m, dtype=int)
        self._frozen = False
        self.force_error_integral = np.zeros(self.m)
        self._last_slip = np.zeros(surface.motion_count)
        #: rates of the last computed sample, integrated over the interval to the next one
        self._pending_rates: tuple[np.ndarray, np.ndarray | None, np.ndarray | None] | None = None

    def step(self, measurement: Measurement, reference: Reference, interval: float | None = None) -> ControlOutput:
        """Torque for this sample from the measurement and reference of this sample.

        ``interval``: time since the previous computed sample (s), over which that sample's
        force error and adaptation rates are integrated first; None means the nominal T.
        """
        if self._pending_rates is not None:
            self._integrate(self.sample_time if interval is None else interval)
        if self.force_filter is not None:
            filtered = self.force_filter.filter(
                measurement.contact_force, self.sample_time if interval is None else interval
            )
            measurement = Measurement(measurement.position, measurement.velocity, filtered)
        g = self.gains
        m = self.m
        kin = task_kinematics(
            self.model, self.surface, measurement.position, measurement.velocity, self.min_singular_value
        )
        normal_force = normal_component(kin.task_jacobian[:m], measurement.contact_force)
        motion_error = kin.motion - reference.motion
        motion_error_rate = kin.motion_velocity - reference.motion_velocity
        force_error = normal_force - reference.normal_force

        # (18) s = [K_f int e_f; de_p + D e_p], (19) reference velocity and acceleration.
        s_f = g.force_gain * self.force_error_integral
        s = np.concatenate([s_f, motion_error_rate + g.motion_error_gain * motion_error])
        z_r = np.concatenate([-s_f, reference.motion_velocity - g.motion_error_gain * motion_error])
        z_v = np.concatenate(
            [
                g.force_gain * reference.normal_force,
                reference.motion_acceleration - g.motion_error_gain * motion_error_rate,
            ]
        )

        y_beta = parameter_regressor(self.model, kin, z_r, z_v, g.force_gain, normal_force)
        slip = self._slip(kin.motion_velocity)
        if self.friction_compensation is FrictionCompensation.MEASURED:
            # (35): B lambda = J_x^-T F_t, with F_t the tangential part of the measured force.
            tangential = measurement.contact_force - kin.task_jacobian[:m].T @ normal_force
            friction_torque = kin.task_jacobian_inv.T @ tangential
            y_mu = None
        else:
            y_mu = friction_regressor(self.surface, kin, slip, normal_force)
            friction_torque = y_mu @ self.friction_estimate

        # (22): T_r = [(I + G_f) lambda_d; 0] + Y_beta beta_hat + Y_mu mu_hat - G_bar_f lambda
        #             - K_bar_p e_p - K_s s
        task_torque = y_beta @ self.parameter_estimate + friction_torque - g.tracking_gain * s
        task_torque[:m] += (1.0 + g.force_feedback_gain) * reference.normal_force - g.force_feedback_gain * normal_force
        task_torque[m:] -= g.position_gain * motion_error
        torque = kin.joint_task_jacobian.T @ task_torque

        signals = ControllerSignals(
            normal_force=normal_force,
            constraint=kin.r[:m],
            force_error=force_error,
            force_error_integral=self.force_error_integral,
            motion=kin.motion,
            motion_velocity=kin.motion_velocity,
            motion_error=motion_error,
            motion_error_rate=motion_error_rate,
            sliding_vector=s,
            parameter_estimate=self.parameter_estimate,
            friction_estimate=self.friction_estimate,
            slip=slip,
            task_torque=task_torque,
            inertia_diagnostic=(self.model, kin, self.parameter_estimate, g.force_gain, g.force_feedback_gain),
        )
        self._pending_rates = self._rates(force_error, y_beta, y_mu, s)
        return ControlOutput(torque, signals)

    def _rates(
        self, force_error: np.ndarray, y_beta: np.ndarray, y_mu: np.ndarray | None, s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """d/dt of int e_f (18), of beta_hat (23) and of mu_hat (24) at this sample (None: not adapted)."""
        if not self.adaptation:
            return force_error, None, None
        beta_rate = np.where(self.estimated_parameters, -self.gains.parameter_adaptation_gain * (y_beta.T @ s), 0.0)
        if self.friction_compensation is not FrictionCompensation.ESTIMATED:
            return force_error, beta_rate, None
        return force_error, beta_rate, -self.gains.friction_adaptation_gain * (y_mu.T @ s)

    def freeze_adaptation(self, frozen: bool) -> None:
        """Hold beta_hat and mu_hat (true) or let (23)-(24) run again (false), from the next sample on.

        The force integral of (18) keeps integrating while frozen: it is the control law's
        state, not an estimate.
        """
        self._frozen = bool(frozen)

    def reset_estimates(self) -> None:
        """beta_hat and mu_hat back to their configured initial values for the next sample.

        The last sample's adaptation rates are dropped, so nothing from before the reset is
        integrated into the new estimates; its force error still enters the force integral.
        """
        self.parameter_estimate = self._initial_parameter_estimate.copy()
        self.friction_estimate = self._initial_friction_estimate.copy()
        if self._pending_rates is not None:
            self._pending_rates = (self._pending_rates[0], None, None)

    def discard_pending_rates(self) -> None:
        """Drop the last sample's rates (force error and (23)-(24)), e.g. when control stops.

        The next sample then integrates nothing: neither the force integral nor the
        estimates change over the gap.
        """
        self._pending_rates = None

    def estimator_state(self) -> EstimatorState:
        """The estimates, their bounds and the projection's activity, at this sample boundary."""
        friction_estimated = self.adaptation and self.friction_compensation is FrictionCompensation.ESTIMATED
        parameter_bounds = self._bounds_or_unbounded(self.parameter_bounds, len(self.parameter_estimate))
        friction_bounds = self._bounds_or_unbounded(self.friction_bounds, self.m)
        parameters_adapted = self.estimated_parameters & self.adaptation
        friction_adapted = np.full(self.m, friction_estimated)
        return EstimatorState(
            law=ESTIMATOR_LAW,
            parameter_estimate=self.parameter_estimate.copy(),
            friction_estimate=self.friction_estimate.copy(),
            estimated_parameters=self.estimated_parameters.copy(),
            friction_estimated=friction_estimated,
            parameter_bounds=parameter_bounds,
            friction_bounds=friction_bounds,
            parameter_at_lower=parameters_adapted & (self.parameter_estimate <= parameter_bounds.lower),
            parameter_at_upper=parameters_adapted & (self.parameter_estimate >= parameter_bounds.upper),
            friction_at_lower=friction_adapted & (self.friction_estimate <= friction_bounds.lower),
            friction_at_upper=friction_adapted & (self.friction_estimate >= friction_bounds.upper),
            parameter_clip_count=self._parameter_clip_count.copy(),
            friction_clip_count=self._friction_clip_count.copy(),
            adaptation=self.adaptation,
            frozen=self._frozen,
        )

    @staticmethod
    def _bounds_or_unbounded(bounds: EstimateBounds | None, size: int) -> EstimateBounds:
        if bounds is None:
            return EstimateBounds(np.full(size, -np.inf), np.full(size, np.inf))
        return EstimateBounds(np.array(bounds.lower, dtype=float), np.array(bounds.upper, dtype=float))

    def _integrate(self, interval: float) -> None:
        """Forward Euler of the last sample's rates over ``interval``: (18)'s integral, (23), (24).

        Each estimate's step is projected onto its box; frozen, only the integral advances.
        """
        force_error, beta_rate, mu_rate = self._pending_rates
        self._pending_rates = None
        self.force_error_integral = self.force_error_integral + interval * force_error
        if self._frozen:
            return
        if beta_rate is not None:
            self.parameter_estimate = self.parameter_estimate + interval * beta_rate
            if self.parameter_bounds is not None and self.parameter_bounds.confines:
                self.parameter_estimate, moved = project_onto_bounds(
                    self.parameter_estimate, self.parameter_bounds, self.estimated_parameters
                )
                self._parameter_clip_count += moved
        if mu_rate is not None:
            self.friction_estimate = self.friction_estimate + interval * mu_rate
            if self.friction_bounds is not None and self.friction_bounds.confines:
                self.friction_estimate, moved = project_onto_bounds(
                    self.friction_estimate, self.friction_bounds, np.ones(self.m, dtype=bool)
                )
                self._friction_clip_count += moved

    def _slip(self, motion_velocity: np.ndarray) -> np.ndarray:
        slip = slip_direction(motion_velocity, self.slip_deadband)
        if slip.any():
            self._last_slip = slip
        elif self.sign_at_rest is SignAtRest.HOLD:
            return self._last_slip
        return slip
