"""The controller's loop, ROS-free: each input validated, the timing rule, the watchdogs, the supervised law.

The controller node translates messages into these calls and publishes what they return;
the offline re-run (``analyze_bag --rerun``) makes the same calls from a bag's messages in
recorded order. One implementation, so a re-run with the recorded parameters gives the
recorded commands.

Inputs are validated (``input_validation``) and a refused one is counted by topic and kind;
accepted ones go to the timing rule (``input_pairing``). ``compute`` runs law (22) with
(23)-(24) through the safety supervisor for the newest paired state; ``watch`` is the
watchdog on the inputs' ages, called between samples. Times are on the node's clock (ns).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from adaptive_force_control.control import input_validation, safety
from adaptive_force_control.control.controller import ControlOutput, Measurement
from adaptive_force_control.control.estimates import warm_up as warm_up_projection
from adaptive_force_control.control.input_pairing import InputPairing
from adaptive_force_control.control.input_validation import (
    InputLimits,
    RejectedInputError,
    check_continuity,
    check_joint_values,
    check_reference,
    check_stamp,
    joint_state_values,
    latest_known_ns,
    wrench_force,
)
from adaptive_force_control.control.loop_inputs import JointStateInput, WrenchInput
from adaptive_force_control.control.loop_outputs import SignalVector, estimate_names, estimate_values, signal_names
from adaptive_force_control.control.supervised_control import SupervisedController, SupervisedStep
from adaptive_force_control.sensing import sensor_frames
from adaptive_force_control.sensing.sensor_frames import contact_force_from_sensor, contact_force_in_task_space
from adaptive_force_control.surfaces.surface import ConstraintSurface
from adaptive_force_control.trajectories.reference_trajectory import NS, SampledTrajectory, TrajectoryError

#: the inputs a watchdog watches: name and age parameter
WATCHED_INPUTS = (
    ("state", "watchdog.state_age"),
    ("wrench", "watchdog.wrench_age"),
    ("reference", "watchdog.reference_age"),
)


@dataclass(frozen=True)
class LoopSettings:
    """What the loop needs besides the supervised law: names, frames, the timing rule, the inputs'
    limits and the watchdogs' ages (s, 0: off; keyed by the parameter names of WATCHED_INPUTS).
    ``wait_for_reference`` (lockstep): a state waits for its reference, with no reference watchdog."""

    joints: tuple[str, ...]
    constraints: tuple[str, ...]
    motions: tuple[str, ...]
    sample_time: float
    task_frame: str
    sensor_frame: str
    sensor_mounting_angle: float
    wrench_skew: float
    max_sample_interval: float
    input_limits: InputLimits
    contact_force_limit: float  # largest |lambda_d| a reference may ask for (N)
    watchdog_ages: dict[str, float]
    wait_for_reference: bool = False


@dataclass(frozen=True)
class InputTopics:
    """The names the loop uses for its inputs in counts and sentences."""

    state: str = "joint state"
    wrench: str = "wrench"
    reference: str = "reference"


@dataclass(slots=True)
class LoopAnswer:
    """A torque to command, and for a computed sample what it was computed from."""

    torque: np.ndarray
    now_ns: int
    stamp_ns: int | None = None  # the state's stamp (None: a safe answer to an unpaired state)
    step: SupervisedStep | None = None
    measurement: Measurement | None = None  # q, dq/dt and F in the task frame, as the law received them
    received: Any = None  # what the caller attached to the state (e.g. its arrival time)

    @property
    def output(self) -> ControlOutput | None:
        return None if self.step is None else self.step.output


@dataclass(slots=True)
class WatchdogAnswer:
    """What a watchdog check asks for: the safe torque, and the reason if the safe state was entered now."""

    torque: np.ndarray
    entered: str | None


class ControlLoop:
    """The controller node's logic on plain values: the supervised law, its surface and the loop's settings."""

    def __init__(
        self,
        supervised: SupervisedController,
        surface: ConstraintSurface,
        settings: LoopSettings,
        topics: InputTopics = InputTopics(),
    ):
        self.settings = settings
        self.topics = topics
        self.model = supervised.model
        self.surface = surface
        self.supervised = supervised
        self.controller = supervised.controller
        self.supervisor = supervised.supervisor
        self.joints = list(settings.joints)
        self.constraints = list(settings.constraints)
        self.motions = list(settings.motions)
        self.estimate_names = estimate_names(self.model.parameter_count, self.constraints)
        self.signal_names = signal_names(self.joints, self.constraints, self.motions)
        self.pairing: InputPairing = InputPairing(
            settings.wrench_skew, settings.max_sample_interval, (topics.state, topics.wrench, topics.reference)
        )
        self.rejected: dict[str, dict[str, int]] = {}  # topic -> kind -> count
        self.received_ns: dict[str, int] = {}  # input -> clock time of its newest accepted message
        self.last_state: tuple[int, np.ndarray] | None = None  # stamp and q of the newest accepted state
        self._signal_vector: SignalVector | None = None  # made at the first sample, from its output's layout
        self._watched = self._watched_inputs(settings)
        # the loop's kernels loaded (or compiled) now, before the first input (the law's: controller.warm_up)
        input_validation.warm_up()
        safety.warm_up()
        warm_up_projection()  # a run-time change of the bounds projects the estimates
        sensor_frames.warm_up(self.model, settings.sensor_mounting_angle)

    # ------------------------------------------------------------------ inputs
    def latest_known_ns(self, now_ns: int) -> int:
        """What the stamp checks measure against: the clock, or the newest accepted state or wrench."""
        return latest_known_ns(now_ns, self.pairing.newest_state_ns, self.pairing.newest_wrench_ns)

    def reject(self, topic: str, error: RejectedInputError) -> RejectedInputError:
        """Count a message that cannot be used, by topic and kind; return the error for the caller's report."""
        kinds = self.rejected.setdefault(topic, {})
        kinds[error.kind] = kinds.get(error.kind, 0) + 1
        return error

    def accept_state(self, state: JointStateInput, now_ns: int, received: Any = None) -> RejectedInputError | None:
        """A joint state: validated, then given to the timing rule; the error if it was refused.
        ``received`` is handed back with the sample computed from it (LoopAnswer.received)."""
        limits = self.settings.input_limits
        stamp_ns = state.stamp_ns
        try:
            q, qd = joint_state_values(state.names, state.position, state.velocity, self.joints)
            check_joint_values(q, qd, limits)
            check_stamp(stamp_ns, self.latest_known_ns(now_ns), limits, "joint state")
            if self.last_state is not None:
                check_continuity(q, stamp_ns, self.last_state[1], self.last_state[0], limits, self.settings.sample_time)
        except RejectedInputError as error:
            return self.reject(self.topics.state, error)
        fresh = self.last_state is None or stamp_ns > self.last_state[0]
        self.pairing.add_state(stamp_ns, (q, qd, received))  # an older stamp is counted stale there
        if fresh:
            self.last_state = (stamp_ns, q)
            self.received_ns["state"] = now_ns
        return None

    def accept_wrench(self, wrench: WrenchInput, now_ns: int) -> RejectedInputError | None:
        """A wrench: validated (a force in the sensor's or the task frame), then given to the timing rule."""
        frames = (self.settings.sensor_frame, self.settings.task_frame)
        try:
            cartesian = wrench_force(wrench.frame_id, wrench.force, wrench.torque, frames, self.settings.input_limits)
            check_stamp(wrench.stamp_ns, self.latest_known_ns(now_ns), self.settings.input_limits, "wrench")
        except RejectedInputError as error:
            return self.reject(self.topics.wrench, error)
        self.received_ns["wrench"] = now_ns
        self.pairing.add_wrench(wrench.stamp_ns, (wrench.frame_id, cartesian[: self.model.position_dimension]))
        return None

    def accept_reference(
        self, make_trajectory: Callable[[], SampledTrajectory], now_ns: int
    ) -> RejectedInputError | None:
        """A reference, converted by ``make_trajectory`` (TrajectoryError: malformed), checked, then buffered."""
        try:
            try:
                trajectory = make_trajectory()
            except TrajectoryError as error:
                raise RejectedInputError("malformed", str(error)) from None
            check_reference(trajectory, self.surface.motion_limits(), self.settings.contact_force_limit)
        except RejectedInputError as error:
            return self.reject(self.topics.reference, error)
        self.received_ns["reference"] = now_ns
        self.pairing.add_reference(trajectory)
        return None

    def contact_force(self, frame: str, reading: np.ndarray, q: np.ndarray) -> np.ndarray:
        """F in the task frame: as read, or turned from the sensor frame with the controller's kinematics."""
        if frame == self.settings.task_frame:
            return contact_force_in_task_space(self.model, reading)
        return contact_force_from_sensor(self.model, q, reading, self.settings.sensor_mounting_angle)

    # ------------------------------------------------------------------ watchdogs
    def _watched_inputs(self, settings: LoopSettings) -> tuple[tuple[str, str, float], ...]:
        """The inputs a watchdog is on for (age limit > 0; the reference's not while states wait for it):
        name, parameter and age limit."""
        ages = settings.watchdog_ages
        return tuple(
            (name, key, ages[key])
            for name, key in WATCHED_INPUTS
            if ages[key] > 0.0 and not (name == "reference" and settings.wait_for_reference)
        )

    def stale_inputs(self, now_ns: int) -> list[tuple[str, str]]:
        """(kind, sentence) for each watched input older than its age limit (once it has been received),
        and for a reference that no longer reaches the newest state (unless states wait for it)."""
        stale = []
        received = self.received_ns
        for name, key, limit in self._watched:
            if name not in received:
                continue
            age = (now_ns - received[name]) * 1e-9
            if age > limit:
                topic = getattr(self.topics, name)
                stale.append((f"stale_{name}", f"no valid {topic} for {age:.3f} s (watchdog {key} = {limit:g} s)"))
        if self.settings.wait_for_reference:
            return stale
        end, newest = self.pairing.references.end_ns(), self.pairing.newest_state_ns
        if end is not None and newest is not None and newest > end:
            stale.append(
                (
                    "stale_reference",
                    f"the {self.topics.reference} trajectory ends {(newest - end) / NS:.3f} s before the newest "
                    "joint state",
                )
            )
        return stale

    def watch(self, now_ns: int) -> WatchdogAnswer | None:
        """Between samples: a stale input starts the safe state at once; while no joint state comes,
        the safe torque is repeated (there is no state to answer). None: nothing to command."""
        if "state" not in self.received_ns:
            return None
        stale = self.stale_inputs(now_ns)
        if stale and self.supervised.watchdog_fault(*stale[0]):
            return WatchdogAnswer(self.safe_torque(), stale[0][1])
        if not self.supervisor.controlling and any(kind == "stale_state" for kind, _ in stale):
            return WatchdogAnswer(self.safe_torque(), None)
        return None

    def safe_torque(self) -> np.ndarray:
        q = self.last_state[1] if self.last_state is not None else np.zeros(self.model.dof)
        return self.supervised.safe_torque(q)

    # ------------------------------------------------------------------ the law
    def compute(self, clock: Callable[[], int]) -> LoopAnswer | None:
        """The law for the newest joint state once the timing rule has paired its inputs; in a safe
        state for a stale input, a state that cannot be paired is answered with the safe torque.
        ``clock()`` (the node's time, ns) is read only when needed: most inputs complete no sample."""
        sample = self.pairing.next_sample()
        if sample is None:
            if self.supervisor.controlling:
                return None
            now_ns = clock()
            if self.stale_inputs(now_ns) and self.pairing.take_pending() is not None:
                return LoopAnswer(self.safe_torque(), now_ns)
            return None
        now_ns = clock()
        q, qd, received = sample.state
        frame, reading = sample.wrench
        measurement = Measurement(q, qd, self.contact_force(frame, reading, q))
        step = self.supervised.step(measurement, sample.reference, sample.interval, self.stale_inputs(now_ns))
        return LoopAnswer(step.command.torque, now_ns, sample.stamp_ns, step, measurement, received)

    def signals(self, answer: LoopAnswer, diagnostics: bool = True) -> list[float]:
        """The ~/signals vector of a computed sample that produced an output (loop_outputs.SignalVector)."""
        step = answer.step
        signals = step.output.signals
        vector = self._signal_vector
        if vector is None or vector.output_slices is not signals.slices:
            vector = self._signal_vector = SignalVector(signals.slices, len(self.constraints), len(self.motions))
        command = step.command
        contact_force = answer.measurement.contact_force
        return vector.values(signals, step.reference, contact_force, command.torque, command.controlling, diagnostics)

    def estimates(self, answer: LoopAnswer) -> list[float]:
        """beta_hat then mu_hat of a computed sample that produced an output."""
        return estimate_values(answer.step.output.signals)

    # ------------------------------------------------------------------ settings
    def apply_settings(self, settings: LoopSettings) -> None:
        """New settings between samples (the names, frames and sample time are those the loop was built with)."""
        self.settings = settings
        self._watched = self._watched_inputs(settings)
        self.pairing.skew_ns = round(settings.wrench_skew * NS)
        self.pairing.max_interval = settings.max_sample_interval
