"""Plant simulator node: the core's ConstrainedPlant behind the standard robot interface.

Publishes /clock, /joint_states (position, velocity, effort = applied torque) and
/ft_sensor/wrench (what a wrist sensor reads) every sample; applies the torques of
/effort_controller/commands (ros2_control forward-command order: the ``joints`` parameter).

Lockstep mode: sample k is published, then the simulator waits for the one command that
answers it, holds it for one sample and publishes sample k + 1. Real-time mode: a wall
timer advances one sample per period with the newest command received (zero-order hold).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from adaptive_force_control.plant import PlantFaultError
from adaptive_force_control.scenario import (
    PLANT_NODE,
    PLANT_SCHEMA,
    SHARED_SCHEMA,
    build_model,
    build_plant,
    build_surface,
)
from adaptive_force_control.sensor_frames import sensor_reading
from adaptive_force_control.task_space import SingularJacobianError

from . import interface
from .node_runtime import StoppableNode, run_node
from .ros_parameters import declare_and_validate

#: exit status of a run the simulated plant ended early (contact lost, workspace, singularity)
PLANT_STOPPED = 3
#: wall seconds without a command after which lockstep repeats the current /clock
CLOCK_REPEAT_PERIOD = 0.1


class PlantSimNode(StoppableNode):
    def __init__(self) -> None:
        super().__init__(PLANT_NODE)
        params = declare_and_validate(self, PLANT_NODE, {**SHARED_SCHEMA, **PLANT_SCHEMA})
        self.params = params
        self.model = build_model(params)
        self.plant = build_plant(params, self.model, build_surface(params))
        self.joints = params["joints"]
        self.period_ns = interface.sample_period_ns(params["sample_time"])
        self.stop_sample = round(params["stop_time"] / params["sample_time"]) if params["stop_time"] > 0 else None
        self.lockstep = params["mode"] == "lockstep"
        qos = interface.LOOP_QOS
        self.clock_pub = self.create_publisher(interface.Clock, interface.CLOCK_TOPIC, qos)
        self.state_pub = self.create_publisher(interface.JointState, interface.JOINT_STATES_TOPIC, qos)
        self.wrench_pub = self.create_publisher(interface.WrenchStamped, interface.WRENCH_TOPIC, qos)
        self.create_subscription(Float64MultiArray, interface.COMMAND_TOPIC, self.on_command, qos)
        self.sample = 0
        self.awaiting_command = False
        self.latest_command: np.ndarray | None = None
        self.started_wall = time.monotonic()
        self.last_progress = -np.inf
        self.published_wall: list[float] = []
        self.latencies: list[float] = []
        self.answered = -1
        self.waiting_since = time.monotonic()  # wall time the current sample was published
        self.ready_timer = self.create_timer(0.02, self.wait_for_graph)
        self.get_logger().info(
            f"{params['mode']} mode, T = {params['sample_time']} s, waiting for "
            f"{params['required_subscribers']} subscriber(s) on each output and a command publisher"
        )

    # -------------------------------------------------------------------------- start-up
    def missing_peers(self) -> list[str]:
        need = self.params["required_subscribers"]
        missing = [
            f"{pub.topic_name} has {pub.get_subscription_count()}/{need} subscribers"
            for pub in (self.clock_pub, self.state_pub, self.wrench_pub)
            if pub.get_subscription_count() < need
        ]
        # rclpy's own /clock readers (use_sim_time) are best effort: only reliable ones are the
        # nodes that follow the clock sample by sample (the trajectory, the recorder)
        followers = sum(
            info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
            for info in self.get_subscriptions_info_by_topic(interface.CLOCK_TOPIC)
        )
        if followers < need:
            missing.append(f"{interface.CLOCK_TOPIC} has {followers}/{need} reliable subscribers")
        if self.count_publishers(interface.COMMAND_TOPIC) < 1:
            missing.append(f"{interface.COMMAND_TOPIC} has no publisher")
        return missing

    def wait_for_graph(self) -> None:
        missing = self.missing_peers()
        if missing:
            if time.monotonic() - self.started_wall > self.params["startup_timeout"]:
                self.request_exit(1, f"graph not ready after {self.params['startup_timeout']} s: {'; '.join(missing)}")
            return
        self.ready_timer.cancel()
        self.get_logger().info("graph ready: starting at t = 0")
        self.publish_sample()
        if self.lockstep:
            self.create_timer(CLOCK_REPEAT_PERIOD, self.while_waiting)
        else:
            self.create_timer(self.period_ns * 1e-9, self.realtime_tick)

    # ----------------------------------------------------------------------- the loop
    def on_command(self, msg: Float64MultiArray) -> None:
        torque = np.array(msg.data, dtype=float)
        if torque.shape != (len(self.joints),):
            self.request_exit(1, f"command has {len(msg.data)} torques, expected {len(self.joints)} ({self.joints})")
            return
        now = time.monotonic()
        if self.answered < self.sample and self.published_wall:
            self.latencies.append(now - self.published_wall[-1])
            self.answered = self.sample
        self.latest_command = torque
        if self.lockstep and self.awaiting_command:
            self.awaiting_command = False
            self.advance(torque)

    def realtime_tick(self) -> None:
        self.advance(self.plant.torque if self.latest_command is None else self.latest_command)

    def advance(self, torque: np.ndarray) -> None:
        if self.stop_sample is not None and self.sample >= self.stop_sample:
            self.request_exit(0, f"simulated {self.sample * self.period_ns * 1e-9:.3f} s: done")
            return
        try:
            self.plant.step(torque)
        except (PlantFaultError, SingularJacobianError) as fault:
            self.request_exit(PLANT_STOPPED, f"the simulated plant stopped the run: {fault}")
            return
        self.sample += 1
        self.publish_sample()

    def publish_sample(self) -> None:
        """Sample k: joint state and the wrench under the torque still held, then /clock."""
        ns = self.sample * self.period_ns
        measured = self.plant.measure()
        reading = sensor_reading(
            self.model, measured.position, measured.contact_force, self.params["sensor.mounting_angle"]
        )
        self.published_wall.append(time.monotonic())
        # what the controller waits for first; /clock (for the trajectory's preview) after
        self.state_pub.publish(
            interface.joint_state_message(
                ns, self.joints, measured.position, measured.velocity, measured.applied_torque
            )
        )
        self.wrench_pub.publish(interface.wrench_message(ns, self.params["sensor.frame_id"], reading))
        self.clock_pub.publish(interface.clock_message(ns))
        self.awaiting_command = True
        self.waiting_since = time.monotonic()
        t = ns * 1e-9
        if t - self.last_progress >= self.params["progress_period"] - 1e-9:
            self.last_progress = t
            total = f" / {self.stop_sample * self.period_ns * 1e-9:.2f}" if self.stop_sample else ""
            self.get_logger().info(f"sim time {t:.2f}{total} s")

    def while_waiting(self) -> None:
        """Lockstep, no command yet: repeat the current /clock, and give up after command_timeout.

        A node whose /clock subscription matched after this sample's clock was sent (rclpy's
        own time-source readers make the subscriber count ambiguous) learns the time from
        the repetition instead of waiting forever for a clock that would never come.
        """
        waited = time.monotonic() - self.waiting_since
        if not self.awaiting_command or waited < CLOCK_REPEAT_PERIOD:
            return
        self.clock_pub.publish(interface.clock_message(self.sample * self.period_ns))
        if waited > self.params["command_timeout"]:
            self.request_exit(
                1,
                f"no command for sample {self.sample} (t = {self.sample * self.period_ns * 1e-9:.3f} s) "
                f"within {self.params['command_timeout']} s",
            )

    def close(self) -> None:
        """Write the real-time figures (latency, period jitter) where asked."""
        path = self.params["stats_output"]
        if not path or len(self.published_wall) < 3:
            return
        periods = np.diff(self.published_wall)
        latencies = np.array(self.latencies)
        stats = {
            "mode": self.params["mode"],
            "samples": len(self.published_wall),
            "period_median_s": float(np.median(periods)),
            "period_p99_s": float(np.percentile(periods, 99)),
            "period_max_s": float(np.max(periods)),
            "period_std_s": float(np.std(periods)),
            "latency_median_s": float(np.median(latencies)) if latencies.size else None,
            "latency_p99_s": float(np.percentile(latencies, 99)) if latencies.size else None,
            "wall_time_s": self.published_wall[-1] - self.published_wall[0],
            "simulated_time_s": (len(self.published_wall) - 1) * self.period_ns * 1e-9,
        }
        Path(path).write_text(json.dumps(stats, indent=2) + "\n")


def main(argv: list[str] | None = None) -> int:
    return run_node(PlantSimNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
