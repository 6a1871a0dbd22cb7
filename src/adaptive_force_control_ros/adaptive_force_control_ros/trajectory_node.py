"""Trajectory node: the desired motion r_pd and normal force lambda_d on /reference, on sim time.

For every sample time t_k seen on /clock it publishes the reference of the samples up to
t_k + preview_samples T (each once, stamped with its own sample time), so that the
controller holds the reference of a sample before that sample's measurement arrives.
"""

from __future__ import annotations

from rclpy.clock import Clock, ClockType

from adaptive_force_control.scenario import SHARED_SCHEMA, TRAJECTORY_NODE, build_trajectory, trajectory_schema

from . import interface
from .node_runtime import StoppableNode, run_node
from .ros_parameters import declare, declare_and_validate


class TrajectoryNode(StoppableNode):
    def __init__(self) -> None:
        super().__init__(TRAJECTORY_NODE)
        shared = declare(self, TRAJECTORY_NODE, SHARED_SCHEMA)
        params = declare_and_validate(self, TRAJECTORY_NODE, {**SHARED_SCHEMA, **trajectory_schema(shared)})
        self.params = params
        self.trajectory = build_trajectory(params)
        self.constraint_names = params["task.constraint_coordinates"]
        self.motion_names = params["task.motion_coordinates"]
        self.period_ns = interface.sample_period_ns(params["sample_time"])
        self.publisher = self.create_publisher(interface.JointTrajectory, interface.REFERENCE_TOPIC, interface.LOOP_QOS)
        self.create_subscription(interface.Clock, interface.CLOCK_TOPIC, self.on_clock, interface.LOOP_QOS)
        self.next_sample = 0
        self.wanted_until = params["preview_samples"]  # t = 0 and its preview, before any clock
        # wall-clock timer: on sim time it would wait for the very clock it is waiting to serve
        self.create_timer(0.02, self.publish_due, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def on_clock(self, msg: interface.Clock) -> None:
        sample = interface.from_stamp(msg.clock) // self.period_ns
        self.wanted_until = max(self.wanted_until, sample + self.params["preview_samples"])
        self.publish_due()

    def publish_due(self) -> None:
        """Publish every wanted sample once the reference has its subscribers (none is lost)."""
        if self.publisher.get_subscription_count() < self.params["required_subscribers"]:
            return
        while self.next_sample <= self.wanted_until:
            ns = self.next_sample * self.period_ns
            reference = self.trajectory.at(ns * 1e-9)
            self.publisher.publish(interface.reference_message(ns, self.constraint_names, self.motion_names, reference))
            self.next_sample += 1


def main(argv: list[str] | None = None) -> int:
    return run_node(TrajectoryNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
