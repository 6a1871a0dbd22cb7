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

import numpy as np

from adaptive_force_control.control import split_step, step_kernels
from adaptive_force_control.control.controller_types import (
    ControllerGains,
    ControllerSignals,
    ControlOutput,
    FrictionCompensation,
    Measurement,
    SignAtRest,
    q_matrix,
)
from adaptive_force_control.control.estimates import ESTIMATOR_LAW, EstimateBounds, EstimatorState, bounds_or_unbounded
from adaptive_force_control.control.force_filter import FirstOrderLowPass
from adaptive_force_control.control.step_layout import (
    BETA_RATE_PENDING,
    FROZEN,
    MU_RATE_PENDING,
    RATES_PENDING,
    StepLayout,
    packed_bounds,
    packed_gains,
    packed_settings,
)
from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface
from adaptive_force_control.trajectories.trajectory import Reference

#: the controller's types live in control.controller_types; its callers import them from here too
__all__ = [
    "AdaptiveForceMotionController",
    "ControlOutput",
    "ControllerGains",
    "ControllerSignals",
    "FrictionCompensation",
    "Measurement",
    "SignAtRest",
    "q_matrix",
]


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
        self.parameter_bounds = parameter_bounds
        self.friction_bounds = friction_bounds
        self._layout = StepLayout(surface.dimension, self.m, k)
        self._memory_slices = self._layout.memory_slices()
        self._output_slices = tuple(self._layout.output_slices().values())
        self._torque_slice = self._output_slices[0]
        #: q, qd, F (n each), r_pd, dr_pd, d2r_pd (n - m each), lambda_d (m): step_kernels.controller_step's inputs
        self._input_size = 3 * self._layout.n + 3 * self._layout.p + self.m
        initial_parameters = np.asarray(parameter_estimate, dtype=float)
        initial_friction = np.asarray(friction_estimate, dtype=float)
        #: the state the step kernels update in place (control.step_layout)
        self._memory = self._layout.memory(initial_parameters, initial_friction)
        self._counts = np.zeros(k + self.m, dtype=np.int64)
        self._initial_parameter_estimate = initial_parameters.copy()
        self._initial_friction_estimate = initial_friction.copy()

    def __setattr__(self, name: str, value: object) -> None:
        """Setting a configuration attribute repacks the kernels' configuration arrays before the next step."""
        object.__setattr__(self, name, value)
        if name in _CONFIGURATION:
            object.__setattr__(self, "_configuration", None)

    def _configure(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The kernels' gains, settings and bounds arrays (control.step_layout) from the attributes."""
        gains = packed_gains(self.gains)
        settings = packed_settings(
            FrictionCompensation(self.friction_compensation),
            bool(self.adaptation),
            SignAtRest(self.sign_at_rest) is SignAtRest.HOLD,
            float(self.slip_deadband),
            float(self.min_singular_value),
            self.estimated_parameters,
        )
        parameter_bounds = bounds_or_unbounded(self.parameter_bounds, self._layout.k)
        bounds = packed_bounds(parameter_bounds, bounds_or_unbounded(self.friction_bounds, self.m))
        object.__setattr__(self, "_configuration", (gains, settings, bounds))
        return gains, settings, bounds

    @property
    def parameter_estimate(self) -> np.ndarray:
        """beta_hat now (a copy); the next sample first adds the pending Euler step of (23), if any."""
        return self._memory[self._memory_slices["parameter_estimate"]].copy()

    @parameter_estimate.setter
    def parameter_estimate(self, value: np.ndarray) -> None:
        self._memory[self._memory_slices["parameter_estimate"]] = value

    @property
    def friction_estimate(self) -> np.ndarray:
        """mu_hat now (a copy)."""
        return self._memory[self._memory_slices["friction_estimate"]].copy()

    @friction_estimate.setter
    def friction_estimate(self, value: np.ndarray) -> None:
        self._memory[self._memory_slices["friction_estimate"]] = value

    @property
    def force_error_integral(self) -> np.ndarray:
        """int e_f of (18) now (a copy)."""
        return self._memory[self._memory_slices["force_error_integral"]].copy()

    @force_error_integral.setter
    def force_error_integral(self, value: np.ndarray) -> None:
        self._memory[self._memory_slices["force_error_integral"]] = value

    def _flag(self, index: int) -> bool:
        return bool(self._memory[self._memory_slices["flags"].start + index] != 0.0)

    def _set_flag(self, index: int, value: bool) -> None:
        self._memory[self._memory_slices["flags"].start + index] = 1.0 if value else 0.0

    def step(self, measurement: Measurement, reference: Reference, interval: float | None = None) -> ControlOutput:
        """Torque for this sample from the measurement and reference of this sample.

        ``interval``: time since the previous computed sample (s), over which that sample's
        force error and adaptation rates are integrated first; None means the nominal T.
        For a model with a kernel kind this is one compiled call (step_kernels.controller_step);
        otherwise the model's own (pinocchio's) calls run between compiled kernels (control.split_step).
        """
        interval = self.sample_time if interval is None else float(interval)
        force = measurement.contact_force
        if self.force_filter is not None:
            force = self.force_filter.filter(force, interval)
        gains, settings, bounds = self._configuration or self._configure()
        model, surface = self.model, self.surface
        kind = model.kernel_kind
        if kind is not None:
            inputs = np.concatenate(
                (
                    measurement.position,
                    measurement.velocity,
                    force,
                    reference.motion,
                    reference.motion_velocity,
                    reference.motion_acceleration,
                    reference.normal_force,
                ),
                dtype=np.float64,
            )
            if inputs.shape != (self._input_size,):
                raise ValueError(f"controller inputs of the wrong sizes: {self._input_sizes(measurement, reference)}")
            q = inputs[: self._layout.n]
            out = step_kernels.controller_step(
                kind,
                model.kernel_parameters,
                surface.kernel_kind,
                surface.kernel_parameters,
                inputs,
                gains,
                settings,
                bounds,
                self._memory,
                self._counts,
                interval,
            )
        else:
            q = _floats(measurement.position)
            references = (reference.motion, reference.motion_velocity, reference.motion_acceleration)
            references = (*references, reference.normal_force)
            out = split_step.split_step(
                model, surface, q, _floats(measurement.velocity), _floats(force), tuple(map(_floats, references)),
                (gains, settings, bounds), self._memory, self._counts, interval,
            )  # fmt: skip
        if out[-2] == 0.0:
            raise SingularJacobianError(
                f"J_q is singular at q = {np.round(q, 6).tolist()} "
                f"(smallest singular value {out[-1]:.3g} < {self.min_singular_value:.3g})"
            )
        return self._output(out, q)

    def _input_sizes(self, measurement: Measurement, reference: Reference) -> str:
        """What was given against what the model and surface need, for an error message."""
        n, p, m = self._layout.n, self._layout.p, self.m
        wanted = {"position": n, "velocity": n, "contact_force": n}
        wanted |= {"motion": p, "motion_velocity": p, "motion_acceleration": p, "normal_force": m}
        given = {name: np.shape(getattr(measurement, name, None)) for name in ("position", "velocity", "contact_force")}
        given |= {name: np.shape(getattr(reference, name)) for name in list(wanted)[3:]}
        return ", ".join(f"{name} {given[name]} (needs ({size},))" for name, size in wanted.items())

    def _output(self, out: np.ndarray, q: np.ndarray) -> ControlOutput:
        """The torque and signals: views of this sample's fresh output array."""
        g = self.gains
        signals = ControllerSignals(out, self._output_slices, (self.model, q, g.force_gain, g.force_feedback_gain))
        return ControlOutput(out[self._torque_slice], signals)

    def warm_up(self) -> None:
        """Compile (or load from the cache) every kernel a step uses, leaving the controller's state untouched.

        Runs one full step on synthetic inputs (the joints at 0.3 rad, at rest, the reference at
        rest) on copies of the state; call it before the first real sample so that the loop never
        compiles. A singular synthetic configuration still compiles everything: the kernels are
        compiled whole on their first call.
        """
        memory, counts = self._memory.copy(), self._counts.copy()
        filter_output = None if self.force_filter is None else self.force_filter.output
        n, m, p = self._layout.n, self.m, self._layout.p
        try:
            measurement = Measurement(np.full(n, 0.3), np.zeros(n), np.zeros(n))
            rest = Reference(0.0, np.zeros(p), np.zeros(p), np.zeros(p), np.zeros(m))
            try:
                self.step(measurement, rest)
                _ = self.step(measurement, rest, self.sample_time).signals.q_sigma_min
            except (SingularJacobianError, np.linalg.LinAlgError):
                pass
            if self.model.kernel_kind is None:
                configuration = self._configuration or self._configure()
                split_step.warm_up_back(self.model, configuration, memory, m, self._output_slices[-1].stop)
        finally:
            self._memory, self._counts = memory, counts
            if self.force_filter is not None:
                self.force_filter.output = filter_output

    def freeze_adaptation(self, frozen: bool) -> None:
        """Hold beta_hat and mu_hat (true) or let (23)-(24) run again (false), from the next sample on.

        The force integral of (18) keeps integrating while frozen: it is the control law's
        state, not an estimate.
        """
        self._set_flag(FROZEN, bool(frozen))

    def reset_estimates(self) -> None:
        """beta_hat and mu_hat back to their configured initial values for the next sample.

        The last sample's adaptation rates are dropped, so nothing from before the reset is
        integrated into the new estimates; its force error still enters the force integral.
        """
        self.parameter_estimate = self._initial_parameter_estimate
        self.friction_estimate = self._initial_friction_estimate
        self._set_flag(BETA_RATE_PENDING, False)
        self._set_flag(MU_RATE_PENDING, False)

    def discard_pending_rates(self) -> None:
        """Drop the last sample's rates (force error and (23)-(24)), e.g. when control stops.

        The next sample then integrates nothing: neither the force integral nor the
        estimates change over the gap.
        """
        self._set_flag(RATES_PENDING, False)

    def estimator_state(self) -> EstimatorState:
        """The estimates, their bounds and the projection's activity, at this sample boundary."""
        friction_estimated = self.adaptation and self.friction_compensation is FrictionCompensation.ESTIMATED
        parameter_bounds = bounds_or_unbounded(self.parameter_bounds, self._layout.k)
        friction_bounds = bounds_or_unbounded(self.friction_bounds, self.m)
        parameters_adapted = self.estimated_parameters & self.adaptation
        friction_adapted = np.full(self.m, friction_estimated)
        parameter_estimate, friction_estimate = self.parameter_estimate, self.friction_estimate
        k = self._layout.k
        return EstimatorState(
            law=ESTIMATOR_LAW,
            parameter_estimate=parameter_estimate,
            friction_estimate=friction_estimate,
            estimated_parameters=self.estimated_parameters.copy(),
            friction_estimated=friction_estimated,
            parameter_bounds=parameter_bounds,
            friction_bounds=friction_bounds,
            parameter_at_lower=parameters_adapted & (parameter_estimate <= parameter_bounds.lower),
            parameter_at_upper=parameters_adapted & (parameter_estimate >= parameter_bounds.upper),
            friction_at_lower=friction_adapted & (friction_estimate <= friction_bounds.lower),
            friction_at_upper=friction_adapted & (friction_estimate >= friction_bounds.upper),
            parameter_clip_count=self._counts[:k].copy(),
            friction_clip_count=self._counts[k:].copy(),
            adaptation=self.adaptation,
            frozen=self._flag(FROZEN),
        )


def _floats(values: np.ndarray) -> np.ndarray:
    """``values`` as a C-contiguous float64 array: one kernel signature, whatever the caller passes."""
    return np.ascontiguousarray(values, dtype=np.float64)


#: the attributes the kernels' configuration arrays are packed from
_CONFIGURATION = frozenset(
    {
        "gains",
        "adaptation",
        "friction_compensation",
        "sign_at_rest",
        "slip_deadband",
        "min_singular_value",
        "estimated_parameters",
        "parameter_bounds",
        "friction_bounds",
    }
)
