"""The plant simulator as a free-running robot driver: the core's FreeRunningSimulator on the graph.

What a ros2_control driver with joint_state_broadcaster and force_torque_sensor_broadcaster
does: its physics runs at ``driver.physics_rate`` on the steady wall clock whether commands
come or not; joint states and wrenches are sampled on their own (optionally jittered)
schedules; stamps are system time, or sim time with /clock (``driver.publish_clock``); the
newest command is applied, and on command loss held or replaced by zero. It also publishes
the plant's ground truth on ~/ground_truth. See ``simulation.free_running_simulator`` for the
rules; this module publishes, logs and keeps the figures of ``stats_output``.
"""

from __future__ import annotations

import json
import time
from array import array
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType

from adaptive_force_control.configuration.simulator_builders import build_free_running_simulator
from adaptive_force_control.simulation.free_running_simulator import COMMAND_GRID, FreeRunningStep, TickSample
from adaptive_force_control.simulation.sensors import true_task_values
from adaptive_force_control_ros.interface import messages, topic_names
from adaptive_force_control_ros.nodes.log_throttle import LogThrottle
from adaptive_force_control_ros.nodes.node_runtime import StoppableNode
from adaptive_force_control_ros.nodes.simulator_driver import (
    PLANT_STOPPED,
    WARNING_PERIOD,
    CommandChecks,
    SensorOutputs,
    command_loss,
    raise_priority,
    spread_figures,
)

#: the ticks' origin this long before their timer's first period begins (ns)
TIMER_PHASE_MARGIN_NS = 10_000


class FreeRunningDriver:
    """Mode free_running on the node it is given: a steady-clock timer at the physics period."""

    def __init__(self, node: StoppableNode, params: dict) -> None:
        self.node = node
        self.params = params
        self.logger = node.get_logger()
        self.simulator, robot, notes = build_free_running_simulator(params)
        for note in notes:
            self.logger.info(note)
        self.sensors = robot.sensors
        self.model, self.surface = robot.model, robot.surface
        self.tick_ns = self.simulator.tick_ns
        truth_names = [
            *(f"motion.{name}" for name in params["task.motion_coordinates"]),
            *(f"normal_force.{name}" for name in params["task.constraint_coordinates"]),
            *(f"torque.{joint}" for joint in params["joints"]),
        ]
        qos = messages.LOOP_QOS
        self.clock_pub = (
            node.create_publisher(messages.Clock, topic_names.CLOCK_TOPIC, qos)
            if params["driver.publish_clock"]
            else None
        )
        self.outputs = SensorOutputs(node, params)
        self.truth_pub = node.create_publisher(messages.JointState, topic_names.GROUND_TRUTH_TOPIC, qos)
        self.clock_out = messages.ClockOut()
        self.truth_out = messages.NamedValuesOut(truth_names)
        self.command_sub = node.create_subscription(
            messages.Float64MultiArray, topic_names.COMMAND_TOPIC, self.on_command, qos
        )
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.started_wall = time.monotonic_ns()
        self.running = False
        self.last_progress = -np.inf
        self.counts = {"states": 0, "wrenches": 0, "commands": 0, "commands_rejected": 0}
        self.checks = CommandChecks(self.logger, len(params["joints"]), params["effort_limits"])
        self.skipped_since_warning = 0
        self.skip_warnings = LogThrottle(WARNING_PERIOD)
        # figures for stats_output (kept only when it is asked for)
        self.keep_stats = bool(params["stats_output"])
        self.state_stamps = array("q")
        self.state_walls = array("q")
        self.command_walls = array("q")
        self.tick_walls = array("q")  # steady time of each tick callback
        self.tick_costs = array("q")  # its duration
        self.tick_steps = array("q")  # physics steps it advanced
        self.cpu_start = 0.0
        self.cpu_end = 0.0
        self.wall_end = 0
        self.run_started_wall = 0
        self.ready_timer = node.create_timer(0.02, self.wait_for_graph, clock=self.steady)
        base = "sim time from 0 with /clock" if self.clock_pub else "system-time stamps, no /clock"
        self.logger.info(
            f"free_running mode: physics {params['driver.physics_rate']} Hz, joint states "
            f"{params['driver.joint_state_rate']} Hz, wrench {params['driver.wrench_rate']} Hz, jitter "
            f"{params['driver.joint_state_jitter']} / {params['driver.wrench_jitter']} s, {base}; "
            f"on command loss ({params['driver.command_timeout']} s): {params['driver.on_command_loss']}; "
            f"waiting for {params['required_state_subscribers']} / {params['required_wrench_subscribers']} "
            "subscriber(s) on joint states / wrench"
        )

    # -------------------------------------------------------------------------- start-up
    def wait_for_graph(self) -> None:
        """A real driver waits for no command publisher and no /clock reader: only the sensor outputs count."""
        missing = self.outputs.missing_subscribers()
        if missing:
            if (time.monotonic_ns() - self.started_wall) * 1e-9 > self.params["startup_timeout"]:
                self.node.request_exit(
                    1, f"graph not ready after {self.params['startup_timeout']} s: {'; '.join(missing)}"
                )
            return
        self.ready_timer.cancel()
        self.logger.info("graph ready: starting at t = 0")
        raise_priority(self.node, self.params)
        self.running = True
        self.cpu_start = time.process_time()
        # The timer fires at its creation time plus whole periods, never before: with the ticks'
        # origin just before that (TIMER_PHASE_MARGIN_NS), each callback finds its tick just
        # reached, so a sample is published at its tick rather than a period later, and its stamp
        # is no earlier than it need be.
        timer = self.node.create_timer(self.tick_ns * 1e-9, self.on_tick, clock=self.steady)
        now_wall, now_system = time.monotonic_ns(), time.time_ns()
        phase = timer.time_until_next_call() - self.tick_ns - TIMER_PHASE_MARGIN_NS
        self.run_started_wall = now_wall + phase
        epoch_ns = 0 if self.clock_pub else now_system + phase
        if self.params["sensing.tare_at_start"]:
            self.logger.info(f"sensing.tare_at_start: {self.sensors.tare()}")
        self.publish(self.simulator.start(self.run_started_wall, epoch_ns))

    # ----------------------------------------------------------------------- the loop
    def on_command(self, msg: messages.Float64MultiArray) -> None:
        """A command, applied from the first plant sample at or after now; a malformed one is refused
        (counted and logged; the robot goes on with what it applies), as a driver's safety layer does."""
        now = time.monotonic_ns()
        torque = self.checks.torque(msg)
        if torque is None:
            self.counts["commands_rejected"] += 1
            return
        self.counts["commands"] += 1
        if self.keep_stats and self.running:
            self.command_walls.append(now)
        self.simulator.command(torque, now)

    def on_tick(self) -> None:
        """Take the commands that have come, let the core integrate to the samples the wall clock has
        reached, and publish them."""
        if not self.running:
            return
        self.take_commands()
        now = time.monotonic_ns()
        # the samples due first (most often computed at the tick before), then the next one ahead
        due = self.simulator.tick(now, ahead=False)
        if not self.handle(due) or not self.handle(self.simulator.tick(now)):
            return
        if self.keep_stats:
            self.tick_walls.append(now)
            self.tick_costs.append(time.monotonic_ns() - now)
            self.tick_steps.append(due.advanced)

    def handle(self, step: FreeRunningStep) -> bool:
        """Say what the core did, publish what it handed out; False once the run has ended."""
        if step.skipped:
            self.note_skipped(step.skipped)
        for gap in step.resumed_after_ns:
            self.logger.warning(f"commands resumed after {gap * 1e-9:.3f} s without one")
        for torque in step.losses:
            self.logger.warning(command_loss(self.params, self.simulator.watchdog, torque))
        for sample in step.published:
            self.publish(sample)
        if step.fault is not None:
            self.stop(PLANT_STOPPED, f"the simulated plant stopped the run: {step.fault}")
            return False
        if step.finished:
            self.stop(0, f"simulated {self.simulator.stop_tick * self.tick_ns * 1e-9:.3f} s: done")
            return False
        return True

    def take_commands(self) -> None:
        """Commands waiting in the subscription, taken here rather than behind queued timer events."""
        with self.command_sub.handle:
            while (taken := self.command_sub.handle.take_message(messages.Float64MultiArray, False)) is not None:
                self.on_command(taken[0])

    def note_skipped(self, skipped: int) -> None:
        self.skipped_since_warning += skipped
        if self.skip_warnings.allow():
            self.logger.warning(
                f"fell behind the wall clock: skipped {self.skipped_since_warning} physics step(s) "
                f"({self.skipped_since_warning * self.tick_ns * 1e-9:.3f} s; {self.simulator.pacer.skipped} in all), "
                "simulated time slips"
            )
            self.skipped_since_warning = 0

    def publish(self, tick_sample: TickSample) -> None:
        """The samples of one physics tick, stamped with its time: the wrench before the joint state,
        which is what the controller computes on (so it finds this tick's wrench already there)."""
        sample = tick_sample.sample
        sim_ns = tick_sample.tick * self.tick_ns
        if self.clock_pub is not None and tick_sample.state_due:  # /clock at the joint-state rate
            self.clock_pub.publish(self.clock_out.message(sim_ns))
        if self.outputs.publish_wrench(sample):
            self.counts["wrenches"] += 1
        if tick_sample.state_due:
            wall = time.monotonic_ns()
            if self.outputs.publish_state(sample):
                self.counts["states"] += 1
                if self.keep_stats:
                    self.state_stamps.append(sample.state.stamp_ns)
                    self.state_walls.append(wall)
            truth = true_task_values(self.model, self.surface, sample.measured)
            self.truth_pub.publish(self.truth_out.message(sample.stamp_ns, truth))
        t = sim_ns * 1e-9
        if t - self.last_progress >= self.params["progress_period"] - 1e-9:
            self.last_progress = t
            stop = self.simulator.stop_tick
            total = f" / {stop * self.tick_ns * 1e-9:.2f}" if stop else ""
            self.logger.info(f"sim time {t:.2f}{total} s")

    def stop(self, code: int, reason: str) -> None:
        self.end_run()
        self.node.request_exit(code, reason)

    def end_run(self) -> None:
        if self.running:
            self.running = False
            self.cpu_end = time.process_time()
            self.wall_end = time.monotonic_ns()

    # ---------------------------------------------------------------------- figures
    def close(self) -> None:
        """Write the driver's figures (counts, stamp intervals, state-to-command latency) where asked."""
        self.end_run()
        path = self.params["stats_output"]
        if not path:
            return
        stats = {
            "mode": "free_running",
            "physics_rate_hz": self.params["driver.physics_rate"],
            **self.counts,
            "integration_steps": self.simulator.integration_steps,
            **{f"commands_refused.{kind}": n for kind, n in self.checks.kinds.items()},
            "command_loss_events": self.simulator.watchdog.loss_events,
            "physics_steps_skipped": self.simulator.pacer.skipped,
            "simulated_time_s": self.simulator.plant.samples * self.tick_ns / COMMAND_GRID * 1e-9,
            "wall_time_s": (self.wall_end - self.run_started_wall) * 1e-9 if self.wall_end else 0.0,
            "cpu_time_s": self.cpu_end - self.cpu_start,
        }
        stats.update(spread_figures("state_stamp_interval", np.diff(np.array(self.state_stamps)) * 1e-9))
        stats.update(spread_figures("tick_interval", np.diff(np.array(self.tick_walls)) * 1e-9))
        stats.update(spread_figures("tick_duration", np.array(self.tick_costs) * 1e-9))
        steps = np.array(self.tick_steps)
        stats["steps_per_tick_max"] = int(steps.max()) if steps.size else None
        stats["ticks_with_catch_up_fraction"] = float(np.mean(steps > 1)) if steps.size else None
        states, commands = np.array(self.state_walls), np.array(self.command_walls)
        following = np.searchsorted(commands, states, side="right")  # first command after each state
        answered = following < commands.size
        latencies = (commands[following[answered]] - states[answered]) * 1e-9
        stats.update(spread_figures("state_to_command_latency", latencies, maximum=False))
        fraction = None
        if states.size > 1:
            fraction = 0.0
            if commands.size:
                first = commands[np.minimum(following[:-1], commands.size - 1)]
                fraction = float(np.mean(answered[:-1] & (first < states[1:])))
        stats["states_answered_before_next_fraction"] = fraction
        Path(path).write_text(json.dumps(stats, indent=2) + "\n")
