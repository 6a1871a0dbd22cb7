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
could not be paired and why, input ages, latency) every ``diagnostics_period``, with the
run's histograms of the state stamp -> command latency and the command period.

The ``realtime.*`` options (docs/realtime.md; all off by default) make it a real-time process:
SCHED_FIFO, CPU affinity, locked memory, the garbage collector out of the steps, and the loop
(the inputs' subscriptions and timers, on a hidden node ``_<name>_loop``) on an executor and
thread of its own, apart from the parameters, services and diagnostics of the main thread. A
lock keeps each step whole against them. What the OS refuses is a warning naming the limit.
"""

from __future__ import annotations

import threading
import time
from array import array
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import SetBool, Trigger

from adaptive_force_control.configuration.controller_builders import build_control_loop
from adaptive_force_control.configuration.controller_schema import CONTROLLER_NODE_SCHEMA
from adaptive_force_control.configuration.controller_updates import apply_parameter_changes
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE
from adaptive_force_control.control.control_loop import WATCHED_INPUTS, InputTopics
from adaptive_force_control.control.input_pairing import Health, Level
from adaptive_force_control.control.input_validation import RejectedInputError
from adaptive_force_control.control.latency_histogram import LoopTiming
from adaptive_force_control.series_statistics import spread
from adaptive_force_control_ros.bags.cdr_messages import Strings
from adaptive_force_control_ros.interface import messages, topic_names
from adaptive_force_control_ros.interface.message_values import joint_state_input, reference_from_cdr, wrench_input
from adaptive_force_control_ros.nodes.controller_diagnostics import estimator_values, format_value
from adaptive_force_control_ros.nodes.log_throttle import LogThrottle
from adaptive_force_control_ros.nodes.node_runtime import StoppableNode, clock_ns, run_node
from adaptive_force_control_ros.nodes.realtime_loop import RealtimeProcess, loop_node
from adaptive_force_control_ros.nodes.realtime_process import RealtimeOptions
from adaptive_force_control_ros.nodes.ros_parameters import declare_and_validate

#: wall seconds between two log lines about the same trouble
WARNING_PERIOD = 2.0
#: wall seconds between two watchdog checks
WATCHDOG_PERIOD = 0.01
TOPICS = InputTopics(topic_names.JOINT_STATES_TOPIC, topic_names.WRENCH_TOPIC, topic_names.REFERENCE_TOPIC)


class ControllerNode(StoppableNode):
    def __init__(self) -> None:
        super().__init__(CONTROLLER_NODE)
        self.params = declare_and_validate(self, CONTROLLER_NODE, CONTROLLER_NODE_SCHEMA)
        params = self.params
        self.loop = build_control_loop(params, TOPICS)
        loop = self.loop
        self.controller = loop.controller
        warm_start = time.perf_counter()
        self.controller.warm_up()  # the compiled kernels loaded (or compiled) before the first state, not in the loop
        self.get_logger().info(f"controller kernels ready in {time.perf_counter() - warm_start:.2f} s")
        self.supervisor = loop.supervisor
        realtime = RealtimeOptions.from_parameters(params)
        #: the loop's subscriptions and timers: on this node, or with realtime.loop_thread on a node of their own
        self.loop_node = loop_node(self, realtime)
        #: held by a step, a watchdog check, a parameter change, a service and a report: each whole
        self.step_lock = threading.Lock()
        qos = messages.LOOP_QOS
        self.command_pub = self.create_publisher(messages.Float64MultiArray, topic_names.COMMAND_TOPIC, qos)
        self.estimates_pub = self.create_publisher(messages.JointState, topic_names.ESTIMATES_TOPIC, qos)
        self.signals_pub = self.create_publisher(messages.JointState, topic_names.SIGNALS_TOPIC, qos)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, topic_names.DIAGNOSTICS_TOPIC, 10)
        self.command_out = messages.CommandOut()
        self.estimates_out = messages.NamedValuesOut(loop.estimate_names)
        self.signals_out = messages.NamedValuesOut(loop.signal_names)
        state_qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=params["state_queue_depth"], reliability=ReliabilityPolicy.RELIABLE
        )
        self.state_sub = self.loop_node.create_subscription(
            messages.JointState, topic_names.JOINT_STATES_TOPIC, partial(self.on_input, self.accept_state), state_qos
        )
        wrench_sub = self.loop_node.create_subscription(
            messages.WrenchStamped, topic_names.WRENCH_TOPIC, partial(self.on_input, self.accept_wrench), qos
        )
        # /reference as CDR bytes: a horizon has a point per sample (1001 at 1 kHz), which rclpy took 17 ms to
        # deserialise in the loop's thread; message_values.reference_from_cdr reads it in 0.5 ms
        self.reference_strings: Strings = {}
        reference_sub = self.loop_node.create_subscription(
            messages.JointTrajectory,
            topic_names.REFERENCE_TOPIC,
            partial(self.on_input, self.accept_reference),
            qos,
            raw=True,
        )
        #: taken in this order before each computation: a state never overtakes what was sent before it
        self.inputs = (
            (reference_sub, self.accept_reference),
            (wrench_sub, self.accept_wrench),
            (self.state_sub, self.accept_state),
        )
        self.create_service(SetBool, "~/freeze_adaptation", self.on_freeze_adaptation)
        self.create_service(Trigger, "~/reset_estimates", self.on_reset_estimates)
        self.outputs_ready = False
        self.latencies: list[float] = []  # state stamp -> command, on the node's clock
        self.processing: list[float] = []  # state received -> command published, wall
        self.timing = LoopTiming()
        self.safe_since_ns: int | None = None
        self.last_level: Level | None = None
        self.warnings = LogThrottle(WARNING_PERIOD)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # wall-clock timers: retry the pending sample once the outputs have their subscribers; report
        self.loop_node.create_timer(0.02, self.compute, clock=steady)
        self.create_timer(params["diagnostics_period"], self.report, clock=steady)
        self.loop_node.create_timer(WATCHDOG_PERIOD, self.watch_inputs, clock=steady)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.process = RealtimeProcess(self, realtime, self.loop_node)
        self.collector = self.process.collector
        self.get_logger().info(
            f"joints {loop.joints}; friction {params['friction_compensation']}; adaptation "
            f"{'on' if params['adaptation'] else 'off'}; "
            f"K_f = {params['force_gain']}, G_f = {params['force_feedback_gain']}; "
            f"wrench skew {params['wrench_skew'] * 1e3:g} ms; torque limits {params['limits.torque']} N m "
            f"({params['limits.torque_action']}); safe torque {params['safety.safe_torque']}"
        )
        self.process.start()

    # ------------------------------------------------------------------ inputs
    def now_ns(self) -> int:
        return clock_ns(self.get_clock())

    def report_rejection(self, topic: str, error: RejectedInputError | None) -> None:
        """A refused message (counted by the loop): reported, never acted on."""
        if error is not None:
            self.warn(f"rejected a {topic} message ({error.kind}): {error.reason}")

    def on_input(self, accept: Callable[[Any], None], msg: Any) -> None:
        """Any input: it and everything waiting behind it are validated, then the newest state computed."""
        accept(msg)
        self.compute()

    def take_waiting(self) -> None:
        """Every input message waiting in the subscriptions, taken now rather than one callback each."""
        for subscription, accept in self.inputs:
            with subscription.handle:
                while (taken := subscription.handle.take_message(subscription.msg_type, subscription.raw)) is not None:
                    accept(taken[0])

    def accept_state(self, msg: messages.JointState) -> None:
        error = self.loop.accept_state(joint_state_input(msg), self.now_ns(), time.monotonic())
        self.report_rejection(topic_names.JOINT_STATES_TOPIC, error)

    def accept_wrench(self, msg: messages.WrenchStamped) -> None:
        self.report_rejection(topic_names.WRENCH_TOPIC, self.loop.accept_wrench(wrench_input(msg), self.now_ns()))

    def accept_reference(self, data: bytes) -> None:
        convert = partial(reference_from_cdr, data, self.loop.constraints, self.loop.motions, self.reference_strings)
        self.report_rejection(topic_names.REFERENCE_TOPIC, self.loop.accept_reference(convert, self.now_ns()))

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
    def watch_inputs(self) -> None:
        """Between samples: the loop's watchdog; the safe torque it asks for is published here."""
        if self.exit_request is not None or not self.subscribers_ready():
            return
        with self.step_lock:
            now = self.now_ns()
            answer = self.loop.watch(now)
            if answer is not None:
                if answer.entered is not None:
                    self.on_safe_entry(answer.entered, now)
                self.command_pub.publish(self.command_out.message(answer.torque))
        self.collector.collect_if_due()

    def on_safe_entry(self, reason: str, now_ns: int) -> None:
        self.safe_since_ns = now_ns
        self.get_logger().error(
            f"safe state ({self.params['safety.safe_torque']} torque): {reason}; control resumes after "
            f"{self.params['safety.resume_samples']} fault-free samples"
        )

    # ------------------------------------------------------------------ the loop
    def compute(self) -> None:
        """A step (whole, counted for the collector), then, between samples, the collection that is due."""
        if self.exit_request is not None or not self.subscribers_ready():
            return
        with self.step_lock:
            self.collector.stepping = True
            try:
                self.step()
            finally:
                self.collector.stepping = False
        self.collector.collect_if_due()

    def step(self) -> None:
        """Take every waiting input, let the loop compute the newest state, publish what it answers."""
        self.take_waiting()
        answer = self.loop.compute(self.now_ns)
        if answer is None:
            return
        now = answer.now_ns
        self.command_pub.publish(self.command_out.message(answer.torque))
        if answer.step is None:
            return  # the safe torque for a state that could not be paired
        published = time.monotonic()
        latency = (now - answer.stamp_ns) * 1e-9
        self.processing.append(published - answer.received)
        self.latencies.append(latency)
        self.timing.record(latency, answer.received, published)
        command = answer.step.command
        if command.entered is not None:
            self.on_safe_entry(command.entered, now)
        if command.resumed:
            away = (now - self.safe_since_ns) * 1e-9 if self.safe_since_ns is not None else 0.0
            self.get_logger().info(
                f"control resumed after {away:.3f} s in the safe state; the reference joins the trajectory over "
                f"{self.params['safety.resume_blend_time']:g} s"
            )
        if answer.output is None:
            return
        loop = self.loop
        self.estimates_pub.publish(self.estimates_out.message(answer.stamp_ns, loop.estimates(answer)))
        self.signals_pub.publish(self.signals_out.message(answer.stamp_ns, loop.signals(answer)))

    def close(self) -> None:
        self.process.close()

    # ------------------------------------------------------------------ services and parameters
    def on_freeze_adaptation(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        with self.step_lock:
            self.controller.freeze_adaptation(request.data)
        response.success = True
        response.message = "adaptation frozen: estimates held" if request.data else "adaptation resumed"
        self.get_logger().info(response.message)
        return response

    def on_reset_estimates(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self.step_lock:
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
            if p.name in CONTROLLER_NODE_SCHEMA
        }
        with self.step_lock:
            self.params, refusal = apply_parameter_changes(self.loop, self.params, changes)
        if refusal is not None:
            self.get_logger().warning(f"parameter change refused: {refusal}")
            return SetParametersResult(successful=False, reason=refusal)
        if changes:
            self.get_logger().info(f"parameters applied from the next sample: {changes}")
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ reporting
    def warn(self, text: str, level: Level = Level.WARN) -> None:
        """A log line, at most one every WARNING_PERIOD (the counts are on /diagnostics)."""
        if self.warnings.allow():
            # (rclpy wants one severity per call site)
            if level is Level.ERROR:
                self.get_logger().error(text)
            else:
                self.get_logger().warning(text)

    def health(self) -> Health:
        """The timing rule's report, with the safety state, rejected messages, the loop's latency and the
        real-time options' states."""
        with self.step_lock:
            health = self.loop_health()
        values = dict(health.values)
        values.update(self.process.values())
        refused = self.process.refused()
        if refused is None:
            return Health(health.level, health.message, values)
        level = Level.WARN if health.level is Level.OK else health.level
        return Health(level, f"{health.message}; refused by the OS: {refused} (see realtime.*.detail)", values)

    def loop_health(self) -> Health:
        """The timing rule's report, with the safety state, rejected messages and the loop's latency."""
        blocked_by = None
        if not self.subscribers_ready():
            need = self.params["required_command_subscribers"]
            blocked_by = f"waiting for {need} subscriber(s) on {topic_names.COMMAND_TOPIC}"
        now = self.now_ns()
        loop = self.loop
        health = loop.pairing.health(now, blocked_by)
        values = dict(health.values)
        for topic, kinds in loop.rejected.items():
            for kind, count in kinds.items():
                values[f"rejected.{topic}.{kind}"] = count
        for name, window in (("latency_s", self.latencies), ("processing_s", self.processing)):
            figures = spread(np.array(window))
            values.update({f"{name}.{stat}": figures[stat] for stat in ("median", "p99")})
            window.clear()
        values.update(self.timing.values())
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
        values.update(estimator_values(self.controller.estimator_state(), loop.estimate_names))
        for name, _ in WATCHED_INPUTS:
            received = loop.received_ns.get(name)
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
        if loop.rejected and level is Level.OK:
            level = Level.WARN
            total = sum(sum(kinds.values()) for kinds in loop.rejected.values())
            message += f"; {total} messages rejected so far"
        return Health(level, message, values)

    def report(self) -> None:
        """/diagnostics, and a log line when the level changes or (throttled) while it is not OK."""
        health = self.health()
        status = DiagnosticStatus(
            level=bytes([int(health.level)]),
            name=f"{self.get_name()}: control loop",
            message=health.message,
            hardware_id=",".join(self.loop.joints),
            values=[KeyValue(key=key, value=format_value(value)) for key, value in health.values.items()],
        )
        report = DiagnosticArray(status=[status])
        report.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(report)
        if health.level is not self.last_level:
            self.warnings.reset()  # a change is always logged
            if health.level is Level.OK:
                self.get_logger().info(health.message)
        if health.level is not Level.OK:
            self.warn(health.message, health.level)
        self.last_level = health.level


def main(argv: list[str] | None = None) -> int:
    return run_node(ControllerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
