"""Adaptive controller node: law (22) with adaptation (23)-(24) of the core, on standard topics.

Inputs are paired by their header stamps (never by arrival order): a sample is computed
when the joint state, the wrench and the reference of the same stamp have all arrived.
Joints are matched by name; the wrench is turned into the contact force F with the
controller's own kinematics (sensor frame or task frame, by ``header.frame_id``).
Outputs: /effort_controller/commands (torques in the order of ``joints``),
~/estimates (beta_hat, mu_hat) and ~/signals (everything a person debugging the loop
needs), both stamped with the sample time.
"""

from __future__ import annotations

import numpy as np
from rclpy.clock import Clock, ClockType

from adaptive_force_control.controller import ControllerSignals, Measurement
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

from . import interface
from .node_runtime import StoppableNode, run_node
from .ros_parameters import declare_and_validate

#: wrenches and references kept at most while no state uses them (2 s at 200 Hz)
BUFFER_LIMIT = 400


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
    signals: ControllerSignals, reference: interface.Reference, contact_force: np.ndarray, torque: np.ndarray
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
        self.period_ns = interface.sample_period_ns(params["sample_time"])
        self.estimate_names = [f"beta_{i + 1}" for i in range(self.model.parameter_count)]
        self.estimate_names += [f"mu.{c}" for c in self.constraints]
        self.signal_names = signal_names(self.joints, self.constraints, self.motions)
        qos = interface.LOOP_QOS
        self.command_pub = self.create_publisher(interface.Float64MultiArray, interface.COMMAND_TOPIC, qos)
        self.estimates_pub = self.create_publisher(interface.JointState, interface.ESTIMATES_TOPIC, qos)
        self.signals_pub = self.create_publisher(interface.JointState, interface.SIGNALS_TOPIC, qos)
        self.create_subscription(interface.JointState, interface.JOINT_STATES_TOPIC, self.on_joint_state, qos)
        self.create_subscription(interface.WrenchStamped, interface.WRENCH_TOPIC, self.on_wrench, qos)
        self.create_subscription(interface.JointTrajectory, interface.REFERENCE_TOPIC, self.on_reference, qos)
        # Only the newest joint state is ever computed: in lockstep there is never more than one
        # pending, and in real time a command for an older state would come too late (a burst
        # of stale commands, at start-up for instance, destabilises the loop like a delay).
        self.state: tuple[int, np.ndarray, np.ndarray] | None = None
        # wrenches and references by stamp, in arrival (= stamp) order
        self.wrenches: dict[int, interface.WrenchStamped] = {}
        self.references: dict[int, interface.Reference] = {}
        self.last_computed = -1
        self.outputs_ready = False
        # wall-clock timer: retries the pending sample once the outputs have their subscribers
        self.create_timer(0.02, self.compute, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"joints {self.joints}; friction {params['friction_compensation']}; adaptation "
            f"{'on' if params['adaptation'] else 'off'}; "
            f"K_f = {params['force_gain']}, G_f = {params['force_feedback_gain']}"
        )

    def on_joint_state(self, msg: interface.JointState) -> None:
        try:
            q, qd = interface.joint_state_by_name(msg, self.joints)
        except KeyError as error:
            self.request_exit(1, f"{interface.JOINT_STATES_TOPIC}: {error}")
            return
        ns = interface.from_stamp(msg.header.stamp)
        if ns > self.last_computed and (self.state is None or ns > self.state[0]):
            self.state = (ns, q, qd)
        self.compute()

    def on_wrench(self, msg: interface.WrenchStamped) -> None:
        frame = msg.header.frame_id
        if frame not in (self.params["sensor.frame_id"], self.params["task.frame_id"]):
            self.request_exit(
                1,
                f"{interface.WRENCH_TOPIC}: frame '{frame}' is neither the sensor frame "
                f"'{self.params['sensor.frame_id']}' nor the task frame '{self.params['task.frame_id']}' "
                "(set sensor.frame_id / task.frame_id)",
            )
            return
        self.store(self.wrenches, interface.from_stamp(msg.header.stamp), msg)

    def on_reference(self, msg: interface.JointTrajectory) -> None:
        try:
            reference = interface.reference_from_message(msg, self.constraints, self.motions)
        except KeyError as error:
            self.request_exit(1, f"{interface.REFERENCE_TOPIC}: {error}")
            return
        self.store(self.references, interface.from_stamp(msg.header.stamp), reference)

    def store(self, buffer: dict, ns: int, value: object) -> None:
        """Keep an input until a state uses it (bounded: the oldest go first)."""
        buffer[ns] = value
        while len(buffer) > BUFFER_LIMIT:
            del buffer[next(iter(buffer))]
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

    def matched_inputs(self, ns: int) -> tuple[interface.WrenchStamped, interface.Reference] | None:
        """The wrench and reference of the same stamp as the joint state ``ns``, if they are here."""
        if ns in self.wrenches and ns in self.references:
            return self.wrenches[ns], self.references[ns]
        return None

    def compute(self) -> None:
        """Run the law for the newest joint state once its wrench and reference are here."""
        if self.state is None or self.exit_request is not None:
            return
        ns, q, qd = self.state
        matched = self.matched_inputs(ns)
        if matched is None or not self.subscribers_ready():
            return
        wrench, reference = matched
        force = self.contact_force(wrench, q)
        try:
            output = self.controller.step(Measurement(q, qd, force), reference)
        except SingularJacobianError as error:
            self.request_exit(1, f"t = {ns * 1e-9:.4f} s: {error}")
            return
        self.command_pub.publish(interface.command_message(output.torque))
        signals = output.signals
        self.estimates_pub.publish(
            interface.named_values_message(
                ns, self.estimate_names, [*signals.parameter_estimate, *signals.friction_estimate]
            )
        )
        self.signals_pub.publish(
            interface.named_values_message(
                ns, self.signal_names, signal_values(signals, reference, force, output.torque)
            )
        )
        self.state = None
        self.last_computed = ns
        for buffer in (self.wrenches, self.references):  # inputs no newer state can use
            while buffer and next(iter(buffer)) <= ns:
                del buffer[next(iter(buffer))]


def main(argv: list[str] | None = None) -> int:
    return run_node(ControllerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
