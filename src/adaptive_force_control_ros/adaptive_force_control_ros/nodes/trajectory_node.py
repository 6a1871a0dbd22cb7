"""Trajectory node: the desired motion r_pd and normal force lambda_d on /reference, over a horizon.

The core's ``ReferencePublisher`` decides when which horizon goes out: the motion starts
``start_delay`` after the stamp of the first joint state the node receives, on the driver's
own time base (no /clock needed), and a new horizon is due once the newest state is past the
middle of the last one. Each message is a ``trajectory_msgs/JointTrajectory`` as
joint_trajectory_controller reads one: header stamp = the motion's start, points every
``point_stride`` sample times over ``horizon`` seconds from the newest state on (points
before the start have negative time_from_start).
"""

from __future__ import annotations

import math

from rclpy.clock import Clock, ClockType
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from adaptive_force_control.configuration.nodes import TRAJECTORY_NODE
from adaptive_force_control.configuration.shared_schema import SHARED_SCHEMA
from adaptive_force_control.configuration.trajectory_builders import build_reference_publisher
from adaptive_force_control.configuration.trajectory_schema import trajectory_schema
from adaptive_force_control.control.input_validation import (
    InputLimits,
    RejectedInputError,
    check_stamp,
    latest_known_ns,
)
from adaptive_force_control_ros.interface import messages, topic_names
from adaptive_force_control_ros.nodes.log_throttle import LogThrottle
from adaptive_force_control_ros.nodes.node_runtime import StoppableNode, clock_ns, run_node
from adaptive_force_control_ros.nodes.ros_parameters import declare, declare_and_validate

#: the node needs only the newest state's stamp
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE)
#: wall seconds between two warnings about ignored states
WARNING_PERIOD = 2.0


class TrajectoryNode(StoppableNode):
    def __init__(self) -> None:
        super().__init__(TRAJECTORY_NODE)
        shared = declare(self, TRAJECTORY_NODE, SHARED_SCHEMA)
        params = declare_and_validate(self, TRAJECTORY_NODE, {**SHARED_SCHEMA, **trajectory_schema(shared)})
        self.params = params
        self.references = build_reference_publisher(params)
        self.publisher = self.create_publisher(messages.JointTrajectory, topic_names.REFERENCE_TOPIC, messages.LOOP_QOS)
        self.reference_out = messages.ReferenceOut(
            params["task.constraint_coordinates"], params["task.motion_coordinates"]
        )
        self.create_subscription(messages.JointState, topic_names.JOINT_STATES_TOPIC, self.on_joint_state, STATE_QOS)
        self.waiting_logged = False
        lead = params["max_stamp_lead"]
        self.stamp_limits = InputLimits(math.inf, math.inf, math.inf, max_stamp_lead=lead, max_stamp_age=0.0)
        self.rejected = 0
        self.warnings = LogThrottle(WARNING_PERIOD)
        # wall-clock timer: publishes what is due once /reference has its subscribers
        self.create_timer(0.02, self.publish_due, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"waiting for the first {topic_names.JOINT_STATES_TOPIC} message: the motion starts "
            f"{params['start_delay']} s after its stamp"
        )

    def on_joint_state(self, msg: messages.JointState) -> None:
        """Only the stamp is used: one far ahead of the node's clock is refused (it would carry the
        reference away from the robot's time)."""
        stamp = messages.from_stamp(msg.header.stamp)
        try:
            now = latest_known_ns(clock_ns(self.get_clock()), self.references.newest_ns)
            check_stamp(stamp, now, self.stamp_limits, "joint state")
        except RejectedInputError as error:
            self.rejected += 1
            if self.warnings.allow():
                self.get_logger().warning(f"ignored a joint state ({self.rejected} in all): {error.reason}")
            return
        if self.references.observe(stamp):
            self.get_logger().info(
                f"first joint state stamped {stamp * 1e-9:.6f} s: the motion starts at "
                f"{self.references.start_ns * 1e-9:.6f} s"
            )
        self.publish_due()

    def publish_due(self) -> None:
        """A new horizon once it is due (none is lost: it waits for the required subscribers)."""
        if not self.references.due():
            return
        if self.publisher.get_subscription_count() < self.params["required_subscribers"]:
            if not self.waiting_logged:
                self.waiting_logged = True
                self.get_logger().info(
                    f"waiting for {self.params['required_subscribers']} subscriber(s) on {topic_names.REFERENCE_TOPIC}"
                )
            return
        self.publisher.publish(self.reference_out.message(self.references.next_horizon()))


def main(argv: list[str] | None = None) -> int:
    return run_node(TrajectoryNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
