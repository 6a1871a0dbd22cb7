"""Adaptive controller node: law (22) with adaptation (23)-(24) of the core, on standard topics.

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

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from adaptive_force_control.controller import ControllerSignals, Measurement
from adaptive_force_control.input_pairing import Health, InputPairing, Level
from adaptive_force_control.metrics import spread
from adaptive_force_control.reference_trajectory import TrajectoryError
from adaptive_force_control.scenario import (
    CONTROLLER_NODE,
    CONTROLLER_SCHEMA,
    SHARED_SCHEMA,
    build_controller,
    build_model,
    build_surface,
)
from adaptive_force_control.sensor_frames import contact_force_from_sensor
from adaptive_force_control.task_space import SingularJacobianError
from adaptive_force_control.trajectory import Reference

from . import interface
from .node_runtime import StoppableNode, run_node
from .reference_conversion import reference_from_message
from .ros_parameters import declare_and_validate

DIAGNOSTICS_TOPIC = "/diagnostics"
#: only the newest joint state is computed: DDS keeps just that one for the controller
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE)
#: wall seconds between two log lines about the same trouble
WARNING_PERIOD = 2.0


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
    names.append("q_sigma_min")
    return names


def signal_values(
    signals: ControllerSignals, reference: Reference, contact_force: np.ndarray, torque: np.ndarray
) -> list[float]:
    """The ~/signals vector in the order of signal_names."""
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
        [signals.q_sigma_min],
    ]
    return [float(v) for part in parts for v in part]


class ControllerNode(StoppableNode):
    def __init__(self) -> None:
        super().__init__(CONTROLLER_NODE)
        params = declare_and_validate(self, CONTROLLER_NODE, {**SHARED_SCHEMA, **CONTROLLER_SCHEMA})
        self.params = params
        self.model = build_model(params)
        self.controller = build_controller(params, self.model, build_surface(params))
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
        self.create_subscription(interface.JointState, interface.JOINT_STATES_TOPIC, self.on_joint_state, STATE_QOS)
        self.create_subscription(interface.WrenchStamped, interface.WRENCH_TOPIC, self.on_wrench, qos)
        self.create_subscription(interface.JointTrajectory, interface.REFERENCE_TOPIC, self.on_reference, qos)
        self.outputs_ready = False
        self.rejected: dict[str, int] = {}
        self.latencies: list[float] = []  # state stamp -> command, on the node's clock
        self.processing: list[float] = []  # state received -> command published, wall
        self.last_level: Level | None = None
        self.last_warning = -np.inf
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # wall-clock timers: retry the pending sample once the outputs have their subscribers; report
        self.create_timer(0.02, self.compute, clock=steady)
        self.create_timer(params["diagnostics_period"], self.report, clock=steady)
        self.get_logger().info(
            f"joints {self.joints}; friction {params['friction_compensation']}; adaptation "
            f"{'on' if params['adaptation'] else 'off'}; "
            f"K_f = {params['force_gain']}, G_f = {params['force_feedback_gain']}; "
            f"wrench skew {params['wrench_skew'] * 1e3:g} ms"
        )

    # ------------------------------------------------------------------ inputs
    def reject(self, kind: str, reason: str) -> None:
        """A message that cannot be used: counted, reported, never acted on."""
        self.rejected[kind] = self.rejected.get(kind, 0) + 1
        self.warn(f"rejected a {kind} message: {reason}")

    def on_joint_state(self, msg: interface.JointState) -> None:
        received = time.monotonic()
        try:
            q, qd = interface.joint_state_by_name(msg, self.joints)
        except KeyError as error:
            self.reject(interface.JOINT_STATES_TOPIC, str(error).strip("'\""))
            return
        self.pairing.add_state(interface.from_stamp(msg.header.stamp), (q, qd, received))
        self.compute()

    def on_wrench(self, msg: interface.WrenchStamped) -> None:
        frame = msg.header.frame_id
        if frame not in (self.params["sensor.frame_id"], self.params["task.frame_id"]):
            self.reject(
                interface.WRENCH_TOPIC,
                f"frame '{frame}' is neither the sensor frame '{self.params['sensor.frame_id']}' nor the task "
                f"frame '{self.params['task.frame_id']}' (set sensor.frame_id / task.frame_id)",
            )
            return
        self.pairing.add_wrench(interface.from_stamp(msg.header.stamp), msg)
        self.compute()

    def on_reference(self, msg: interface.JointTrajectory) -> None:
        try:
            trajectory = reference_from_message(msg, self.constraints, self.motions)
        except TrajectoryError as error:
            self.reject(interface.REFERENCE_TOPIC, str(error))
            return
        self.pairing.add_reference(trajectory)
        self.compute()

    def contact_force(self, wrench: interface.WrenchStamped, q: np.ndarray) -> np.ndarray:
        reading = interface.wrench_force(wrench)
        if wrench.header.frame_id == self.params["task.frame_id"]:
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

    # ------------------------------------------------------------------ the loop
    def compute(self) -> None:
        """Run the law for the newest joint state once the timing rule has paired its inputs."""
        if self.exit_request is not None or not self.subscribers_ready():
            return
        sample = self.pairing.next_sample()
        if sample is None:
            return
        q, qd, received = sample.state
        force = self.contact_force(sample.wrench, q)
        try:
            output = self.controller.step(Measurement(q, qd, force), sample.reference, sample.interval)
        except SingularJacobianError as error:
            self.request_exit(1, f"t = {sample.stamp_ns * 1e-9:.4f} s: {error}")
            return
        self.command_pub.publish(interface.command_message(output.torque))
        self.processing.append(time.monotonic() - received)
        self.latencies.append((self.get_clock().now().nanoseconds - sample.stamp_ns) * 1e-9)
        signals = output.signals
        self.estimates_pub.publish(
            interface.named_values_message(
                sample.stamp_ns, self.estimate_names, [*signals.parameter_estimate, *signals.friction_estimate]
            )
        )
        self.signals_pub.publish(
            interface.named_values_message(
                sample.stamp_ns, self.signal_names, signal_values(signals, sample.reference, force, output.torque)
            )
        )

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
        """The timing rule's report, with rejected messages and the loop's latency added."""
        blocked_by = None if self.subscribers_ready() else (
            f"waiting for {self.params['required_command_subscribers']} subscriber(s) on {interface.COMMAND_TOPIC}"
        )
        health = self.pairing.health(self.get_clock().now().nanoseconds, blocked_by)
        values = dict(health.values)
        for kind, count in self.rejected.items():
            values[f"rejected.{kind}"] = count
        for name, window in (("latency_s", self.latencies), ("processing_s", self.processing)):
            figures = spread(np.array(window))
            values.update({f"{name}.{stat}": figures[stat] for stat in ("median", "p99")})
            window.clear()
        level, message = health.level, health.message
        if self.rejected and level is Level.OK:
            level = Level.WARN
            message += f"; rejected so far: {self.rejected}"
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
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)
        if health.level is not self.last_level:
            self.last_warning = -np.inf  # a change is always logged
            if health.level is Level.OK:
                self.get_logger().info(health.message)
        if health.level is not Level.OK:
            self.warn(health.message, health.level)
        self.last_level = health.level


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
