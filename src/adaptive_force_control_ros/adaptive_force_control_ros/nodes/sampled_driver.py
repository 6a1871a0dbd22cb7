"""The plant simulator's lockstep and real-time driver: the core's SampledSimulator on the graph.

Lockstep: sample k is published (joint state, wrench, then /clock), and the one command that
answers it advances the plant; a sample no command can answer (a reading late or lost) is
held over without waiting. Real time: the brakes hold the robot at t = 0 until the first
command (sample 0 is offered again every CLOCK_REPEAT_PERIOD, so the nodes may start in any
order), then a wall timer advances one sample per period with the newest command, and a
command older than ``driver.command_timeout`` is lost (``driver.on_command_loss``). See
``simulation.sampled_simulator`` for the rules; this module only publishes and logs.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from rclpy.qos import ReliabilityPolicy

from adaptive_force_control.configuration.simulator_builders import build_sampled_simulator
from adaptive_force_control.simulation.sampled_simulator import SimulatorStep
from adaptive_force_control.simulation.sensors import SensorSample
from adaptive_force_control_ros.interface import messages, topic_names
from adaptive_force_control_ros.nodes.node_runtime import StoppableNode
from adaptive_force_control_ros.nodes.simulator_driver import (
    PLANT_STOPPED,
    CommandChecks,
    SensorOutputs,
    command_loss,
    raise_priority,
    spread_figures,
)

#: wall seconds without a command after which lockstep repeats the current /clock
CLOCK_REPEAT_PERIOD = 0.1


class SampledDriver:
    """Lockstep or real-time mode on the node it is given."""

    def __init__(self, node: StoppableNode, params: dict) -> None:
        self.node = node
        self.params = params
        self.logger = node.get_logger()
        self.simulator, robot = build_sampled_simulator(params, params["mode"])
        self.sensors = robot.sensors
        self.outputs = SensorOutputs(node, params)
        self.clock_pub = node.create_publisher(messages.Clock, topic_names.CLOCK_TOPIC, messages.LOOP_QOS)
        self.clock_out = messages.ClockOut()
        node.create_subscription(
            messages.Float64MultiArray, topic_names.COMMAND_TOPIC, self.on_command, messages.LOOP_QOS
        )
        self.checks = CommandChecks(self.logger, len(params["joints"]), params["effort_limits"])
        self.started_wall = time.monotonic()
        self.last_progress = -np.inf
        self.published_wall: list[float] = []
        self.latencies: list[float] = []
        self.answered = -1
        self.waiting_since = time.monotonic()  # wall time the current sample was published
        self.ready_timer = node.create_timer(0.02, self.wait_for_graph)
        self.logger.info(
            f"{params['mode']} mode, T = {params['sample_time']} s, waiting for "
            f"{params['required_state_subscribers']} / {params['required_wrench_subscribers']} / "
            f"{params['required_clock_subscribers']} subscriber(s) on joint states / wrench / clock, "
            "and a command publisher"
        )

    # -------------------------------------------------------------------------- start-up
    def missing_peers(self) -> list[str]:
        missing = self.outputs.missing_subscribers()
        # rclpy's own /clock readers (use_sim_time) are best effort: only reliable ones are the
        # nodes that record or follow the clock sample by sample (the recorder)
        need = self.params["required_clock_subscribers"]
        followers = sum(
            info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
            for info in self.node.get_subscriptions_info_by_topic(topic_names.CLOCK_TOPIC)
        )
        if followers < need:
            missing.append(f"{topic_names.CLOCK_TOPIC} has {followers}/{need} reliable subscribers")
        if self.node.count_publishers(topic_names.COMMAND_TOPIC) < 1:
            missing.append(f"{topic_names.COMMAND_TOPIC} has no publisher")
        return missing

    def wait_for_graph(self) -> None:
        missing = self.missing_peers()
        if missing:
            if time.monotonic() - self.started_wall > self.params["startup_timeout"]:
                self.node.request_exit(
                    1, f"graph not ready after {self.params['startup_timeout']} s: {'; '.join(missing)}"
                )
            return
        self.ready_timer.cancel()
        self.logger.info(
            "graph ready: starting at t = 0"
            + ("" if self.simulator.lockstep else " on the wall clock (brakes on until the first command)")
        )
        if not self.simulator.lockstep:
            raise_priority(self.node, self.params)
        if self.params["sensing.tare_at_start"]:
            self.logger.info(f"sensing.tare_at_start: {self.sensors.tare()}")
        self.handle(self.simulator.start(), "the first reading is late or lost")
        self.node.create_timer(CLOCK_REPEAT_PERIOD, self.while_waiting)

    # ----------------------------------------------------------------------- the loop
    def on_command(self, msg: messages.Float64MultiArray) -> None:
        torque = self.checks.torque(msg)
        if torque is None:
            return
        now = time.monotonic()
        if self.answered < self.simulator.sample and self.published_wall:
            self.latencies.append(now - self.published_wall[-1])
            self.answered = self.simulator.sample
        self.handle(self.simulator.command(torque, time.monotonic_ns()), "first command")

    def realtime_tick(self) -> None:
        time_before = self.simulator.time
        step = self.simulator.tick(time.monotonic_ns())
        if step.command_lost:
            loss = command_loss(self.params, self.simulator.watchdog, self.simulator.plant.torque)
            self.logger.error(f"t = {time_before:.3f} s: {loss}")
        self.handle(step)

    def handle(self, step: SimulatorStep, release_reason: str = "") -> None:
        """Say what the core did, publish what it handed out, end the run where it ended."""
        if step.resumed_after_ns is not None:
            self.logger.warning(f"commands resumed after {step.resumed_after_ns * 1e-9:.3f} s without one")
        if step.released:
            self.logger.info(f"{release_reason}: brakes off, running on the wall clock")
            self.node.create_timer(self.simulator.period_ns * 1e-9, self.realtime_tick)
        for sample in step.published:
            self.publish(sample)
        if step.fault is not None:
            self.node.request_exit(PLANT_STOPPED, f"the simulated plant stopped the run: {step.fault}")
        elif step.finished:
            self.node.request_exit(0, f"simulated {self.simulator.time:.3f} s: done")

    def publish(self, sample: SensorSample, repeat: bool = False) -> None:
        """A sample: the joint state and the wrench that arrive now, then /clock (for the trajectory's
        preview). ``repeat``: sample k once more (not counted in the figures, the wait goes on)."""
        if not repeat:
            self.published_wall.append(time.monotonic())
        self.outputs.publish_state(sample)
        self.outputs.publish_wrench(sample)
        self.clock_pub.publish(self.clock_out.message(sample.stamp_ns))
        if repeat:
            return
        self.waiting_since = time.monotonic()
        t = sample.stamp_ns * 1e-9
        if t - self.last_progress >= self.params["progress_period"] - 1e-9:
            self.last_progress = t
            stop = self.simulator.stop_sample
            total = f" / {stop * self.simulator.period_ns * 1e-9:.2f}" if stop else ""
            self.logger.info(f"sim time {t:.2f}{total} s")

    def while_waiting(self) -> None:
        """No command yet: repeat the current /clock (lockstep) or the whole sample (real time, brakes
        on), and give up after command_timeout.

        A node whose /clock subscription matched after this sample's clock was sent (rclpy's
        own time-source readers make the subscriber count ambiguous) learns the time from
        the repetition instead of waiting forever for a clock that would never come.
        """
        waited = time.monotonic() - self.waiting_since
        if not self.simulator.awaiting_command or waited < CLOCK_REPEAT_PERIOD:
            return
        if self.simulator.braked:  # real time, before the first command: the whole sample again
            self.publish(self.simulator.repeat(), repeat=True)
        else:
            self.clock_pub.publish(self.clock_out.message(self.simulator.sample * self.simulator.period_ns))
        if waited > self.params["command_timeout"]:
            self.node.request_exit(
                1,
                f"no command for sample {self.simulator.sample} (t = {self.simulator.time:.3f} s) "
                f"within {self.params['command_timeout']} s",
            )

    # ---------------------------------------------------------------------- figures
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
            **spread_figures("period", periods),
            "period_std_s": float(np.std(periods)),
            **spread_figures("latency", latencies, maximum=False),
            "commands_refused": self.checks.total,
            **{f"commands_refused.{kind}": n for kind, n in self.checks.kinds.items()},
            "command_loss_events": self.simulator.watchdog.loss_events,
            "wall_time_s": self.published_wall[-1] - self.published_wall[0],
            "simulated_time_s": (len(self.published_wall) - 1) * self.simulator.period_ns * 1e-9,
        }
        Path(path).write_text(json.dumps(stats, indent=2) + "\n")
