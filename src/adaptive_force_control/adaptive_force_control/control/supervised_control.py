"""The law under the safety supervisor: one step for every runner (in-process and the node).

Per sample: while control is coming back from the safe state the reference is blended
(``ResumeBlend``); the law (22)-(24) runs; the supervisor (safety.py) limits its torque or
keeps the safe torque; while it is not controlling, the controller's integrators do not
take the sample. The safe state ends at the sample that completes the supervisor's
fault-free count; control resumes at the next one on a motion reference that starts
where the robot is, moving as it moves, and joins the trajectory over ``blend_time``, so
that the robot, left behind by its reference while it was safe, is not thrown at it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from adaptive_force_control.control.controller import AdaptiveForceMotionController, ControlOutput, Measurement
from adaptive_force_control.control.safety import SafeTorque, SafetySupervisor, SupervisedTorque
from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.trajectories.trajectory import Reference


def smoothstep(tau: float) -> tuple[float, float, float]:
    """s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] and its first two derivatives in tau:
    0 -> 1 with zero slope and curvature at both ends."""
    tau = min(max(tau, 0.0), 1.0)
    s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


@dataclass(frozen=True)
class ResumeBlend:
    """The motion from where the robot is to the trajectory over ``duration``: with the robot's motion
    carried on, h(t) = r_p0 + v_0 (t - start), r_b = h + s (r_pd - h) and its derivatives by the product
    rule. lambda_d is not blended: the law presses from the released contact to lambda_d as it does at
    t = 0 from lambda(0) = 0."""

    start: float  # s, on the reference's time base
    duration: float
    motion: np.ndarray  # r_p0
    motion_velocity: np.ndarray  # v_0

    def done(self, time: float) -> bool:
        return time >= self.start + self.duration

    def apply(self, reference: Reference) -> Reference:
        elapsed = reference.time - self.start
        s, ds, dds = smoothstep(elapsed / self.duration)
        ds, dds = ds / self.duration, dds / self.duration**2
        gap = reference.motion - (self.motion + self.motion_velocity * elapsed)
        velocity_gap = reference.motion_velocity - self.motion_velocity
        return replace(
            reference,
            motion=reference.motion - (1.0 - s) * gap,
            motion_velocity=self.motion_velocity + s * velocity_gap + ds * gap,
            motion_acceleration=s * reference.motion_acceleration + 2.0 * ds * velocity_gap + dds * gap,
        )


@dataclass(slots=True)
class SupervisedStep:
    command: SupervisedTorque
    output: ControlOutput | None  # None: the law could not run at this sample
    reference: Reference  # the reference the law was given


class SupervisedController:
    """The controller, its supervisor and the return to the reference after a safe state."""

    def __init__(
        self,
        controller: AdaptiveForceMotionController,
        supervisor: SafetySupervisor,
        model: RobotModel,
        safe_torque: SafeTorque,
        blend_time: float,
    ):
        self.controller = controller
        self.supervisor = supervisor
        self.model = model
        self.safe_kind = SafeTorque(safe_torque)
        self.blend_time = float(blend_time)
        self.blend: ResumeBlend | None = None

    def safe_torque(self, q: np.ndarray) -> np.ndarray:
        """Zero, or g(q) of (1) with the estimated parameters."""
        if self.safe_kind is SafeTorque.GRAVITY:
            return self.model.gravity(q, self.controller.parameter_estimate)
        return np.zeros(self.model.dof)

    def step(
        self,
        measurement: Measurement,
        reference: Reference,
        interval: float | None,
        faults: list[tuple[str, str]] | None = None,
    ) -> SupervisedStep:
        """One sample: ``interval`` as for the controller (None: the nominal T); ``faults`` found by
        the caller at this sample (stale inputs), each (kind, sentence)."""
        found = list(faults or [])
        if self.blend is not None:
            if self.blend.done(reference.time):
                self.blend = None
            else:
                reference = self.blend.apply(reference)
        try:
            output = self.controller.step(measurement, reference, interval)
        except SingularJacobianError as error:
            output = None
            found.append(("law", f"t = {reference.time:.4f} s: {error}"))
        law_torque = None
        if output is not None:
            law_torque = output.torque
            contact = self.supervisor.contact_fault(output.signals.normal_force, output.signals.constraint)
            if contact is not None:
                found.append(contact)
        period = self.controller.sample_time if interval is None else interval
        command = self.supervisor.supervise(law_torque, found, lambda: self.safe_torque(measurement.position), period)
        if not command.controlling:
            self.controller.discard_pending_rates()
            self.blend = None
        if command.resumed and output is not None and self.blend_time > 0.0:
            signals = output.signals
            self.blend = ResumeBlend(
                reference.time, self.blend_time, signals.motion.copy(), signals.motion_velocity.copy()
            )
        return SupervisedStep(command, output, reference)

    def watchdog_fault(self, kind: str, reason: str) -> bool:
        """A fault found between samples (a stale input); True if it starts the safe state."""
        started = self.supervisor.enter_safe(kind, reason)
        if started:
            self.controller.discard_pending_rates()
            self.blend = None
        return started
