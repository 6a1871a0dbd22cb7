"""Adaptive controller node: law (22) with adaptation (23)-(24) of the core, on standard topics.

Trusts no input: every joint state, wrench and /reference is validated (input_validation)
before it reaches the core; a bad one is refused, counted by kind and reported. The core's
safety supervisor limits the torque and watches the contact; watchdogs on the inputs'
ages and any fault put it in the safe state (the safe torque, said on /diagnostics and in
the log) until ``safety.resume_samples`` fault-free samples. Gains, limits and the other
RUNTIME_PARAMETERS can be set at run time (validated as at start-up, applied between
samples); any other change is refused with the reason. Services: ~/freeze_adaptation
(std_srvs/SetBool) and ~/reset_estimates (std_srvs/Trigger).

The core's timing rule (``input_pairing``) decides what to compute: the newest joint state,
with the newest wrench stamped within ``wrench_skew`` of it and the /reference trajectory
sampled at its stamp; (18), (23)-(24) integrate over the measured interval between computed
samples. One rule for lockstep simulation and free-running drivers alike. Joints are
matched by name; the wrench is turned into the contact force F with the controller's own
kinematics (sensor frame or task frame, by ``header.frame_id``).
Outputs: /effort_controller/commands (torques in the order of ``joints``),
~/estimates (beta_hat, mu_hat) and ~/signals (everything a person debugging the loop
needs), both stamped with the state's stamp, and /diagnostics (what was computed, what
could not be paired and why, input ages, latency) every ``diagnostics_period``.
"""

from __future__ import annotations

import time
from array import array

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import SetBool, Trigger

from adaptive_force_control.controller import ControllerSignals, EstimatorState, Measurement
from adaptive_force_control.input_pairing import Health, InputPairing, Level
from adaptive_force_control.input_validation import (
    RejectedInputError,
    check_continuity,
    check_joint_values,
    check_reference,
    check_stamp,
    joint_state_values,
    latest_known_ns,
    wrench_force,
)
from adaptive_force_control.metrics import spread
from adaptive_force_control.parameters import ConfigError
from adaptive_force_control.reference_trajectory import NS, TrajectoryError
from adaptive_force_control.scenario import (
    CONTROLLER_NODE,
    CONTROLLER_SCHEMA,
    RUNTIME_PARAMETERS,
    SHARED_SCHEMA,
    apply_supervised_settings,
    build_input_limits,
    build_model,
    build_supervised_controller,
    build_surface,
    validate_node,
)
from adaptive_force_control.sensor_frames import contact_force_from_sensor
from adaptive_force_control.trajectory import Reference

from . import interface
from .node_runtime import StoppableNode, run_node
from .reference_conversion import reference_from_message
from .ros_parameters import declare_and_validate

DIAGNOSTICS_TOPIC = "/diagnostics"
#: wall seconds between two log lines about the same trouble
WARNING_PERIOD = 2.0
#: wall seconds between two watchdog checks
WATCHDOG_PERIOD = 0.01
#: the inputs a watchdog watches: name, topic, age parameter
WATCHED_INPUTS = (
    ("state", interface.JOINT_STATES_TOPIC, "watchdog.state_age"),
    ("wrench", interface.WRENCH_TOPIC, "watchdog.wrench_age"),
    ("reference", interface.REFERENCE_TOPIC, "watchdog.reference_age"),
)


def signal_names(joints: list[str], constraints: list[str], motions: list[str]) -> list[str]:
    """Element names of the ~/signals vector, in order."""
    names = [f"normal_force.{c}" for c in constraints]
    names += [f"normal_force_reference.{c}" for c in constraints]
    names += [f"force_error.{c}" for c in constraints]
    names += [f"force_error_integral.{c}" for c in constraints]
    names += [f"motion.{p}" for p in motions]
    names += [f"motion_velocity.{p}" for p in motions]
    names += [f"motion_reference.{p}" for p in motions]
    names += [f"motion_velocity_reference.{p}" for p in motions]
    names += [f"motion_error.{p}" for p in motions]
    names += [f"motion_error_rate.{p}" for p in motions]
    names += [f"sliding_vector.{r}" for r in [*constraints, *motions]]
    names += [f"task_torque.{r}" for r in [*constraints, *motions]]
    names += [f"slip.{p}" for p in motions]
    names += ["contact_force.x", "contact_force.y"]
    names += [f"torque.{j}" for j in joints]
    names += ["q_sigma_min", "controlling"]
    return names


def signal_values(
    signals: ControllerSignals, reference: Reference, contact_force: np.ndarray, torque: np.ndarray, controlling: bool
) -> list[float]:
    """The ~/signals vector in the order of signal_names (torque: what was commanded)."""
    parts = [
        signals.normal_force,
        reference.normal_force,
        signals.force_error,
        signals.force_error_integral,
        signals.motion,
        signals.motion_velocity,
        reference.motion,
        reference.motion_velocity,
        signals.motion_error,
        signals.motion_error_rate,
        signals.sliding_vector,
        signals.task_torque,
        signals.slip,
        contact_force,
        torque,
        [signals.q_sigma_min, float(controlling)],
    ]
    return [float(v) for part in parts for v in part]


class ControllerNode(StoppableNode):
    def __init__(self) -> None:
        super().__init__(CONTROLLER_NODE)
        self.schema = {**SHARED_SCHEMA, **CONTROLLER_SCHEMA}
        params = declare_and_validate(self, CONTROLLER_NODE, self.schema)
        self.params = params
        self.model = build_model(params)
        self.surface = build_surface(params)
        self.supervised = build_supervised_controller(params, self.model, self.surface)
        self.controller = self.supervised.controller
        self.supervisor = self.supervised.supervisor
        self.input_limits = build_input_limits(params)
        self.joints = params["joints"]
        self.constraints = params["task.constraint_coordinates"]
        self.motions = params["task.motion_coordinates"]
        self.estimate_names = [f"beta_{i + 1}" for i in range(self.model.parameter_count)]
        self.estimate_names += [f"mu.{c}" for c in self.constraints]
        self.signal_names = signal_names(self.joints, self.constraints, self.motions)
        self.pairing: InputPairing = InputPairing(
            params["wrench_skew"],
            params["max_sample_interval"],
            (interface.JOINT_STATES_TOPIC, interface.WRENCH_TOPIC, interface.REFERENCE_TOPIC),
        )
        qos = interface.LOOP_QOS
        self.command_pub = self.create_publisher(interface.Float64MultiArray, interface.COMMAND_TOPIC, qos)
        self.estimates_pub = self.create_publisher(interface.JointState, interface.ESTIMATES_TOPIC, qos)
        self.signals_pub = self.create_publisher(interface.JointState, interface.SIGNALS_TOPIC, qos)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        state_qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=params["state_queue_depth"], reliability=ReliabilityPolicy.RELIABLE
        )
        self.state_sub = self.create_subscription(
            interface.JointState, interface.JOINT_STATES_TOPIC, self.on_input, state_qos
        )
        wrench_sub = self.create_subscription(interface.WrenchStamped, interface.WRENCH_TOPIC, self.on_input, qos)
        reference_sub = self.create_subscription(
            interface.JointTrajectory, interface.REFERENCE_TOPIC, self.on_input, qos
        )
        #: taken in this order before each computation: a state never overtakes what was sent before it
        self.inputs = (
            (reference_sub, interface.JointTrajectory, self.accept_reference),
            (wrench_sub, interface.WrenchStamped, self.accept_wrench),
            (self.state_sub, interface.JointState, self.accept_state),
        )
        self.accept_by_type = {kind: accept for _, kind, accept in self.inputs}
        self.create_service(SetBool, "~/freeze_adaptation", self.on_freeze_adaptation)
        self.create_service(Trigger, "~/reset_estimates", self.on_reset_estimates)
        self.outputs_ready = False
        self.rejected: dict[str, dict[str, int]] = {}  # topic -> kind -> count
        self.received_ns: dict[str, int] = {}  # input -> node-clock time of its newest accepted message
        self.last_state: tuple[int, np.ndarray] | None = None  # stamp and q of the newest accepted state
        self.latencies: list[float] = []  # state stamp -> command, on the node's clock
        self.processing: list[float] = []  # state received -> command published, wall
        self.safe_since_ns: int | None = None
        self.last_level: Level | None = None
        self.last_warning = -np.inf
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # wall-clock timers: retry the pending sample once the outputs have their subscribers; report
        self.create_timer(0.02, self.compute, clock=steady)
        self.create_timer(params["diagnostics_period"], self.report, clock=steady)
        self.create_timer(WATCHDOG_PERIOD, self.watch_inputs, clock=steady)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.get_logger().info(
            f"joints {self.joints}; friction {params['friction_compensation']}; adaptation "
            f"{'on' if params['adaptation'] else 'off'}; "
            f"K_f = {params['force_gain']}, G_f = {params['force_feedback_gain']}; "
            f"wrench skew {params['wrench_skew'] * 1e3:g} ms; torque limits {params['limits.torque']} N m "
            f"({params['limits.torque_action']}); safe torque {params['safety.safe_torque']}"
        )

    # ------------------------------------------------------------------ inputs
    def now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def latest_known_ns(self, now_ns: int) -> int:
        """What the stamp checks measure against: the clock, or the newest accepted state or wrench."""
        return latest_known_ns(now_ns, self.pairing.newest_state_ns, self.pairing.newest_wrench_ns)

    def reject(self, topic: str, error: RejectedInputError) -> None:
        """A message that cannot be used: counted by kind, reported, never acted on."""
        kinds = self.rejected.setdefault(topic, {})
        kinds[error.kind] = kinds.get(error.kind, 0) + 1
        self.warn(f"rejected a {topic} message ({error.kind}): {error.reason}")

    def on_input(self, msg: interface.JointState | interface.WrenchStamped | interface.JointTrajectory) -> None:
        """Any input: it and everything waiting behind it are validated, then the newest state computed."""
        self.accept_by_type[type(msg)](msg)
        self.compute()

    def take_waiting(self) -> None:
        """Every input message waiting in the subscriptions, taken now rather than one callback each."""
        for subscription, kind, accept in self.inputs:
            with subscription.handle:
                while (taken := subscription.handle.take_message(kind, False)) is not None:
                    accept(taken[0])

    def accept_state(self, msg: interface.JointState) -> None:
        received = time.monotonic()
        now = self.now_ns()
        stamp = interface.from_stamp(msg.header.stamp)
        limits = self.input_limits
        try:
            q, qd = joint_state_values(msg.name, msg.position, msg.velocity, self.joints)
            check_joint_values(q, qd, limits)
            check_stamp(stamp, self.latest_known_ns(now), limits, "joint state")
            if self.last_state is not None:
                check_continuity(q, stamp, self.last_state[1], self.last_state[0], limits, self.params["sample_time"])
        except RejectedInputError as error:
            self.reject(interface.JOINT_STATES_TOPIC, error)
            return
        fresh = self.last_state is None or stamp > self.last_state[0]
        self.pairing.add_state(stamp, (q, qd, received))  # an older stamp is counted stale there
        if fresh:
            self.last_state = (stamp, q)
            self.received_ns["state"] = now

    def accept_wrench(self, msg: interface.WrenchStamped) -> None:
        now = self.now_ns()
        stamp = interface.from_stamp(msg.header.stamp)
        frames = (self.params["sensor.frame_id"], self.params["task.frame_id"])
        w = msg.wrench
        try:
            force = wrench_force(
                msg.header.frame_id,
                (w.force.x, w.force.y, w.force.z),
                (w.torque.x, w.torque.y, w.torque.z),
                frames,
                self.input_limits,
            )
            check_stamp(stamp, self.latest_known_ns(now), self.input_limits, "wrench")
        except RejectedInputError as error:
            self.reject(interface.WRENCH_TOPIC, error)
            return
        self.received_ns["wrench"] = now
        self.pairing.add_wrench(stamp, (msg.header.frame_id, force[: self.surface.dimension]))

    def accept_reference(self, msg: interface.JointTrajectory) -> None:
        try:
            try:
                trajectory = reference_from_message(msg, self.constraints, self.motions)
            except TrajectoryError as error:
                raise RejectedInputError("malformed", str(error)) from None
            check_reference(trajectory, self.surface.motion_limits(), self.params["limits.contact_force"])
        except RejectedInputError as error:
            self.reject(interface.REFERENCE_TOPIC, error)
            return
        self.received_ns["reference"] = self.now_ns()
        self.pairing.add_reference(trajectory)

    def contact_force(self, frame: str, reading: np.ndarray, q: np.ndarray) -> np.ndarray:
        if frame == self.params["task.frame_id"]:
            return reading
        return contact_force_from_sensor(self.model, q, reading, self.params["sensor.mounting_angle"])

    def subscribers_ready(self) -> bool:
        """Outputs matched as required (so that nothing the controller publishes is lost)."""
        if not self.outputs_ready:
            monitors = self.params["required_monitor_subscribers"]
            self.outputs_ready = (
                self.command_pub.get_subscription_count() >= self.params["required_command_subscribers"]
                and self.estimates_pub.get_subscription_count() >= monitors
                and self.signals_pub.get_subscription_count() >= monitors
            )
        return self.outputs_ready

    # ------------------------------------------------------------------ watchdogs
    def stale_inputs(self, now_ns: int) -> list[tuple[str, str]]:
        """(kind, sentence) for each watched input older than its age limit (once it has been received),
        and for a reference that no longer reaches the newest state."""
        stale = []
        for name, topic, key in WATCHED_INPUTS:
            limit = self.params[key]
            if limit <= 0.0 or name not in self.received_ns:
                continue
            age = (now_ns - self.received_ns[name]) * 1e-9
            if age > limit:
                stale.append((f"stale_{name}", f"no valid {topic} for {age:.3f} s (watchdog {key} = {limit:g} s)"))
        end, newest = self.pairing.references.end_ns(), self.pairing.newest_state_ns
        if end is not None and newest is not None and newest > end:
            stale.append(
                (
                    "stale_reference",
                    f"the {interface.REFERENCE_TOPIC} trajectory ends {(newest - end) / NS:.3f} s before the newest "
                    "joint state",
                )
            )
        return stale

    def watch_inputs(self) -> None:
        """Between samples: a stale input starts the safe state at once; while no joint state comes,
        the safe torque is repeated here (there is no state to answer)."""
        if self.exit_request is not None or not self.subscribers_ready() or "state" not in self.received_ns:
            return
        now = self.now_ns()
        stale = self.stale_inputs(now)
        if stale and self.supervised.watchdog_fault(*stale[0]):
            self.on_safe_entry(stale[0][1], now)
            self.publish_safe_torque()
        elif not self.supervisor.controlling and any(kind == "stale_state" for kind, _ in stale):
            self.publish_safe_torque()

    def safe_torque(self) -> np.ndarray:
        q = self.last_state[1] if self.last_state is not None else np.zeros(self.model.dof)
        return self.supervised.safe_torque(q)

    def publish_safe_torque(self) -> None:
        self.command_pub.publish(interface.command_message(self.safe_torque()))

    def on_safe_entry(self, reason: str, now_ns: int) -> None:
        self.safe_since_ns = now_ns
        self.get_logger().error(
            f"safe state ({self.params['safety.safe_torque']} torque): {reason}; control resumes after "
            f"{self.params['safety.resume_samples']} fault-free samples"
        )

    # ------------------------------------------------------------------ the loop
    def compute(self) -> None:
        """Run the law for the newest joint state once the timing rule has paired its inputs; in a
        safe state for a stale input a state that cannot be paired is answered with the safe torque."""
        if self.exit_request is not None or not self.subscribers_ready():
            return
        self.take_waiting()
        sample = self.pairing.next_sample()
        if sample is None:
            # safe because an input is stale: the pending state will not pair, so it is answered now
            stale = not self.supervisor.controlling and self.stale_inputs(self.now_ns())
            if stale and self.pairing.take_pending() is not None:
                self.publish_safe_torque()
            return
        q, qd, received = sample.state
        frame, reading = sample.wrench
        force = self.contact_force(frame, reading, q)
        now = self.now_ns()
        stepped = self.supervised.step(
            Measurement(q, qd, force), sample.reference, sample.interval, self.stale_inputs(now)
        )
        command = stepped.command
        self.command_pub.publish(interface.command_message(command.torque))
        self.processing.append(time.monotonic() - received)
        self.latencies.append((now - sample.stamp_ns) * 1e-9)
        if command.entered is not None:
            self.on_safe_entry(command.entered, now)
        if command.resumed:
            away = (now - self.safe_since_ns) * 1e-9 if self.safe_since_ns is not None else 0.0
            self.get_logger().info(
                f"control resumed after {away:.3f} s in the safe state; the reference joins the trajectory over "
                f"{self.params['safety.resume_blend_time']:g} s"
            )
        if stepped.output is None:
            return
        signals = stepped.output.signals
        self.estimates_pub.publish(
            interface.named_values_message(
                sample.stamp_ns, self.estimate_names, [*signals.parameter_estimate, *signals.friction_estimate]
            )
        )
        self.signals_pub.publish(
            interface.named_values_message(
                sample.stamp_ns,
                self.signal_names,
                signal_values(signals, stepped.reference, force, command.torque, command.controlling),
            )
        )

    # ------------------------------------------------------------------ services and parameters
    def on_freeze_adaptation(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.controller.freeze_adaptation(request.data)
        response.success = True
        response.message = "adaptation frozen: estimates held" if request.data else "adaptation resumed"
        self.get_logger().info(response.message)
        return response

    def on_reset_estimates(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.controller.reset_estimates()
        response.success = True
        response.message = (
            f"estimates reset to beta_hat = {self.controller.parameter_estimate.tolist()}, "
            f"mu_hat = {self.controller.friction_estimate.tolist()}"
        )
        self.get_logger().info(response.message)
        return response

    def on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Applied between samples when valid as at start-up; refused with the reason otherwise."""
        changes = {
            p.name: list(p.value) if isinstance(p.value, list | tuple | array) else p.value
            for p in parameters
            if p.name in self.schema
        }
        fixed = sorted(
            name for name, value in changes.items() if name not in RUNTIME_PARAMETERS and value != self.params[name]
        )
        if fixed:
            return self.refuse(f"{fixed} cannot change while the node runs (restart it with the new value)")
        try:
            validated = validate_node(CONTROLLER_NODE, {**self.params, **changes}, self.schema)
        except ConfigError as error:
            return self.refuse(str(error))
        self.params = validated
        apply_supervised_settings(self.supervised, validated)
        self.input_limits = build_input_limits(validated)
        self.pairing.skew_ns = round(validated["wrench_skew"] * NS)
        self.pairing.max_interval = validated["max_sample_interval"]
        if changes:
            self.get_logger().info(f"parameters applied from the next sample: {changes}")
        return SetParametersResult(successful=True)

    def refuse(self, reason: str) -> SetParametersResult:
        self.get_logger().warning(f"parameter change refused: {reason}")
        return SetParametersResult(successful=False, reason=reason)

    # ------------------------------------------------------------------ reporting
    def warn(self, text: str, level: Level = Level.WARN) -> None:
        """A log line, at most one every WARNING_PERIOD (the counts are on /diagnostics)."""
        now = time.monotonic()
        if now - self.last_warning >= WARNING_PERIOD:
            self.last_warning = now
            # (rclpy wants one severity per call site)
            if level is Level.ERROR:
                self.get_logger().error(text)
            else:
                self.get_logger().warning(text)

    def health(self) -> Health:
        """The timing rule's report, with the safety state, rejected messages and the loop's latency."""
        blocked_by = (
            None
            if self.subscribers_ready()
            else (
                f"waiting for {self.params['required_command_subscribers']} subscriber(s) on {interface.COMMAND_TOPIC}"
            )
        )
        now = self.now_ns()
        health = self.pairing.health(now, blocked_by)
        values = dict(health.values)
        for topic, kinds in self.rejected.items():
            for kind, count in kinds.items():
                values[f"rejected.{topic}.{kind}"] = count
        for name, window in (("latency_s", self.latencies), ("processing_s", self.processing)):
            figures = spread(np.array(window))
            values.update({f"{name}.{stat}": figures[stat] for stat in ("median", "p99")})
            window.clear()
        supervisor = self.supervisor
        counts = supervisor.counts
        values.update(
            {
                "safety.controlling": supervisor.controlling,
                "safety.fault": supervisor.fault,
                "safety.contact": supervisor.contact.value,
                "safety.saturated": counts.saturated,
                "safety.rate_limited": counts.rate_limited,
                "safety.safe_samples": counts.safe_samples,
                **{f"safety.entries.{kind}": n for kind, n in counts.entries.items()},
            }
        )
        values.update(estimator_values(self.controller.estimator_state(), self.estimate_names))
        for name, _, _ in WATCHED_INPUTS:
            received = self.received_ns.get(name)
            values[f"watchdog.{name}_age_s"] = None if received is None else (now - received) * 1e-9
        level, message = health.level, health.message
        if not supervisor.controlling:
            level = Level.ERROR
            message = (
                f"SAFE STATE ({self.params['safety.safe_torque']} torque): {supervisor.fault}; "
                f"{supervisor.clean_samples}/{self.params['safety.resume_samples']} fault-free samples to resume"
                + (f" (latest sample: {supervisor.latest_fault}); " if supervisor.latest_fault else "; ")
                + message
            )
        if self.rejected and level is Level.OK:
            level = Level.WARN
            total = sum(sum(kinds.values()) for kinds in self.rejected.values())
            message += f"; {total} messages rejected so far"
        return Health(level, message, values)

    def report(self) -> None:
        """/diagnostics, and a log line when the level changes or (throttled) while it is not OK."""
        health = self.health()
        status = DiagnosticStatus(
            level=bytes([int(health.level)]),
            name=f"{self.get_name()}: control loop",
            message=health.message,
            hardware_id=",".join(self.joints),
            values=[KeyValue(key=key, value=format_value(value)) for key, value in health.values.items()],
        )
        report = DiagnosticArray(status=[status])
        report.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(report)
        if health.level is not self.last_level:
            self.last_warning = -np.inf  # a change is always logged
            if health.level is Level.OK:
                self.get_logger().info(health.message)
        if health.level is not Level.OK:
            self.warn(health.message, health.level)
        self.last_level = health.level


def estimator_values(state: EstimatorState, names: list[str]) -> dict[str, object]:
    """The estimator's state for /diagnostics: law, frozen, each estimate with its bounds and clip count
    (``names``: beta_1 .. beta_k, then mu per constraint)."""
    values: dict[str, object] = {"estimator.law": f"{state.law}, no covariance", "estimator.frozen": state.frozen}
    columns = zip(
        np.concatenate([state.parameter_estimate, state.friction_estimate]),
        np.concatenate([state.parameter_bounds.lower, state.friction_bounds.lower]),
        np.concatenate([state.parameter_bounds.upper, state.friction_bounds.upper]),
        np.concatenate([state.parameter_at_lower, state.friction_at_lower]),
        np.concatenate([state.parameter_at_upper, state.friction_at_upper]),
        np.concatenate([state.parameter_clip_count, state.friction_clip_count]),
        strict=True,
    )
    for name, (value, lower, upper, at_lower, at_upper, clipped) in zip(names, columns, strict=True):
        side = "at lower" if at_lower else "at upper" if at_upper else "inside"
        values[f"estimator.{name}"] = float(value)
        values[f"estimator.{name}.bounds"] = f"[{lower:g}, {upper:g}] ({side})"
        values[f"estimator.{name}.clipped"] = int(clipped)
    return values


def format_value(value: object) -> str:
    """A KeyValue's text: numbers to 6 significant digits, a missing figure as 'none'."""
    if value is None:
        return "none"
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    return str(value)


def main(argv: list[str] | None = None) -> int:
    return run_node(ControllerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
