"""Plant simulator node: the core's ConstrainedPlant behind the standard robot interface.

Publishes /clock, /joint_states (position, velocity, effort = applied torque) and
/ft_sensor/wrench (what a wrist sensor reads) every sample; applies the torques of
/effort_controller/commands (ros2_control forward-command order: the ``joints`` parameter).

Lockstep mode: sample k is published, then the simulator waits for the one command that
answers it, holds it for one sample and publishes sample k + 1. Real-time mode: until the
first command the brakes hold the robot at t = 0 and sample 0 is sent again every 0.1 s
(so the nodes may start in any order, and a first message lost costs nothing); from the
first command on, a wall timer advances one sample per period with the newest command
received (zero-order hold), and, like a driver's safety controller, it stops applying a
command older than driver.command_timeout (driver.on_command_loss: zero torque, or hold it).
Every command is validated first (size, finite, within ``effort_limits``): a bad one is
refused, counted and logged, and the plant goes on with what it applied.

Free-running mode (FreeRunningDriver): the simulator behaves like a real robot's driver
(ros2_control with joint_state_broadcaster and force_torque_sensor_broadcaster). Its
physics runs at driver.physics_rate on the steady wall clock whether commands come or
not; joint states and wrenches are sampled on their own (optionally jittered) schedules;
stamps are system time, or sim time with /clock (driver.publish_clock); the newest
command is applied, and on command loss held or replaced by zero. It also publishes the
plant's ground truth on ~/ground_truth.

Sensing (``sensing.*``, off by default; the core's sensing.SensorChain): in every mode the
joint states and wrenches pass through the sensor chain (bias, noise, delay in samples of
their own stream with honest stamps, dropped messages). In lockstep a sample whose joint
state or wrench does not arrive (the first ``sensing.delay`` samples, a dropped message)
cannot be answered: the simulator holds the torque it applies for that sample and advances
without waiting (the rule of lockstep_sensing, which the in-process runner follows too).
``~/tare_wrench`` (std_srvs/Trigger) zeroes the force sensor at the present load, as a real
sensor's tare does; its reply says what true load was on the sensor then.
"""

from __future__ import annotations

import json
import math
import os
import time
from array import array
from collections import deque
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.publisher import Publisher
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from adaptive_force_control.configuration.nodes import PLANT_NODE
from adaptive_force_control.configuration.plant_builders import build_plant, build_sensing
from adaptive_force_control.configuration.plant_schema import PLANT_NODE_SCHEMA
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.control.input_validation import RejectedInputError, check_command
from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.plants.rigid_plant import PlantFaultError, PlantMeasurement
from adaptive_force_control.sensing.sensor_chain import SensorChain
from adaptive_force_control.sensing.sensor_frames import sensor_reading
from adaptive_force_control.sensing.sensor_schedule import CommandWatchdog, PhysicsPacer, SensorSchedule, rate_period_ns
from adaptive_force_control.series_statistics import spread

from . import interface
from .node_runtime import StoppableNode, run_node
from .ros_parameters import declare_and_validate

#: exit status of a run the simulated plant ended early (contact lost, workspace, singularity)
PLANT_STOPPED = 3
#: wall seconds without a command after which lockstep repeats the current /clock
CLOCK_REPEAT_PERIOD = 0.1
#: free-running: plant samples per physics tick; a command takes effect at the first one after its arrival
COMMAND_GRID = 10
#: free-running: the ticks start this fraction of a tick before their timer (1 / margin)
TIMER_PHASE_MARGIN = 10
#: free-running: a backlog of physics steps longer than this (s) is skipped, not caught up
MAX_CATCH_UP = 0.05
#: free-running: wall seconds between two warnings about skipped physics steps, or refused commands
SKIP_WARNING_PERIOD = 1.0
#: free-running: the plant's true task coordinates, normal force and applied torque (relative name)
GROUND_TRUTH_TOPIC = "~/ground_truth"
#: the force sensor's tare (std_srvs/Trigger; relative name)
TARE_SERVICE = "~/tare_wrench"


def missing_sensor_subscribers(params: dict, state_pub: Publisher, wrench_pub: Publisher) -> list[str]:
    """What the joint-state and wrench outputs still lack of their required subscribers."""
    missing = []
    for pub, need in (
        (state_pub, params["required_state_subscribers"]),
        (wrench_pub, params["required_wrench_subscribers"]),
    ):
        if pub.get_subscription_count() < need:
            missing.append(f"{pub.topic_name} has {pub.get_subscription_count()}/{need} subscribers")
    return missing


class CommandRefusals:
    """Refused commands, counted by kind, with a warning at most every SKIP_WARNING_PERIOD."""

    def __init__(self, logger) -> None:
        self.logger = logger
        self.kinds: dict[str, int] = {}
        self.total = 0
        self.last_warning = -np.inf

    def refuse(self, error: RejectedInputError) -> None:
        self.total += 1
        self.kinds[error.kind] = self.kinds.get(error.kind, 0) + 1
        now = time.monotonic()
        if now - self.last_warning >= SKIP_WARNING_PERIOD:
            self.last_warning = now
            self.logger.warning(
                f"refused a command ({error.kind}): {error.reason}; {self.total} refused in all, "
                "the plant goes on with what it applied"
            )


def command_loss(params: dict, watchdog: CommandWatchdog, torque: np.ndarray) -> str:
    """What the simulator does now that its command is lost, in a sentence."""
    action = (
        "applying zero torque"
        if watchdog.action == "zero"
        else f"holding the last torque {np.round(torque, 6).tolist()}"
    )
    return f"no command for {params['driver.command_timeout']} s: {action}"


def tare_wrench(
    sensing: SensorChain, model: RobotModel, measured: PlantMeasurement, mounting_angle: float
) -> Trigger.Response:
    """Tare the simulated force sensor at the plant's present load; the reply names that load."""
    reading = sensor_reading(model, measured.position, measured.contact_force, mounting_angle)
    return Trigger.Response(success=True, message=f"t = {measured.time:.4f} s: {sensing.tare_wrench(reading)}")


class PlantSimNode(StoppableNode):
    def __init__(self) -> None:
        super().__init__(PLANT_NODE)
        params = declare_and_validate(self, PLANT_NODE, PLANT_NODE_SCHEMA)
        self.params = params
        self.driver: FreeRunningDriver | None = None
        if params["mode"] == "free_running":
            self.driver = FreeRunningDriver(self, params)
            return
        self.model = build_model(params)
        surface = build_surface(params)
        self.plant = build_plant(params, self.model, surface)
        self.sensing = build_sensing(params, self.model, surface)
        self.create_service(Trigger, TARE_SERVICE, self.on_tare)
        self.joints = params["joints"]
        self.period_ns = interface.sample_period_ns(params["sample_time"])
        self.stop_sample = round(params["stop_time"] / params["sample_time"]) if params["stop_time"] > 0 else None
        self.lockstep = params["mode"] == "lockstep"
        qos = interface.LOOP_QOS
        self.clock_pub = self.create_publisher(interface.Clock, interface.CLOCK_TOPIC, qos)
        self.state_pub = self.create_publisher(interface.JointState, interface.JOINT_STATES_TOPIC, qos)
        self.wrench_pub = self.create_publisher(interface.WrenchStamped, interface.WRENCH_TOPIC, qos)
        self.clock_out = interface.ClockOut()
        self.state_out = interface.JointStateOut(self.joints)
        self.wrench_out = interface.WrenchOut(params["sensor.frame_id"])
        self.create_subscription(Float64MultiArray, interface.COMMAND_TOPIC, self.on_command, qos)
        self.sample = 0
        self.awaiting_command = False
        self.effort_limits = np.array(params["effort_limits"])
        self.refusals = CommandRefusals(self.get_logger())
        self.watchdog = CommandWatchdog(
            self.plant.torque, round(params["driver.command_timeout"] * 1e9), params["driver.on_command_loss"]
        )
        self.braked = not self.lockstep  # real time: the robot is held until the first command
        self.started_wall = time.monotonic()
        self.last_progress = -np.inf
        self.published_wall: list[float] = []
        self.latencies: list[float] = []
        self.answered = -1
        self.waiting_since = time.monotonic()  # wall time the current sample was published
        self.ready_timer = self.create_timer(0.02, self.wait_for_graph)
        self.get_logger().info(
            f"{params['mode']} mode, T = {params['sample_time']} s, waiting for "
            f"{params['required_state_subscribers']} / {params['required_wrench_subscribers']} / "
            f"{params['required_clock_subscribers']} subscriber(s) on joint states / wrench / clock, "
            "and a command publisher"
        )

    # -------------------------------------------------------------------------- start-up
    def missing_peers(self) -> list[str]:
        missing = missing_sensor_subscribers(self.params, self.state_pub, self.wrench_pub)
        # rclpy's own /clock readers (use_sim_time) are best effort: only reliable ones are the
        # nodes that record or follow the clock sample by sample (the recorder)
        need = self.params["required_clock_subscribers"]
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
        self.get_logger().info(
            "graph ready: starting at t = 0"
            + ("" if self.lockstep else " on the wall clock (brakes on until the first command)")
        )
        if self.params["sensing.tare_at_start"]:
            self.get_logger().info(f"sensing.tare_at_start: {self.on_tare(None, Trigger.Response()).message}")
        answered = self.publish_sample()
        self.create_timer(CLOCK_REPEAT_PERIOD, self.while_waiting)
        if not answered:  # the sensors' first reading is late or lost: no command can answer it
            if self.lockstep:
                self.advance(self.plant.torque)
            else:
                self.release_brakes("the first reading is late or lost")

    # ----------------------------------------------------------------------- the loop
    def on_command(self, msg: Float64MultiArray) -> None:
        try:
            torque = check_command(msg.data, len(self.joints), self.effort_limits)
        except RejectedInputError as error:
            self.refusals.refuse(error)
            return
        now = time.monotonic()
        if self.answered < self.sample and self.published_wall:
            self.latencies.append(now - self.published_wall[-1])
            self.answered = self.sample
        gap = self.watchdog.receive(torque, time.monotonic_ns())
        if gap is not None:
            self.get_logger().warning(f"commands resumed after {gap * 1e-9:.3f} s without one")
        if self.braked:
            self.release_brakes("first command")
            self.advance(torque)
        elif self.lockstep and self.awaiting_command:
            self.awaiting_command = False
            self.advance(torque)

    def release_brakes(self, why: str) -> None:
        """Real time: from now on one sample per period of the wall clock."""
        self.braked = False
        self.awaiting_command = False
        self.get_logger().info(f"{why}: brakes off, running on the wall clock")
        self.create_timer(self.period_ns * 1e-9, self.realtime_tick)

    def realtime_tick(self) -> None:
        torque, lost = self.watchdog.torque(time.monotonic_ns())
        if lost:
            self.get_logger().error(
                f"t = {self.sample * self.period_ns * 1e-9:.3f} s: {command_loss(self.params, self.watchdog, torque)}"
            )
        self.advance(torque)

    def advance(self, torque: np.ndarray) -> None:
        """Hold ``torque`` for a sample and publish the next; in lockstep go on holding it over the
        samples no command can answer (a reading missing)."""
        while True:
            if self.stop_sample is not None and self.sample >= self.stop_sample:
                self.request_exit(0, f"simulated {self.sample * self.period_ns * 1e-9:.3f} s: done")
                return
            try:
                self.plant.step(torque)
            except (PlantFaultError, SingularJacobianError) as fault:
                self.request_exit(PLANT_STOPPED, f"the simulated plant stopped the run: {fault}")
                return
            self.sample += 1
            if self.publish_sample() or not self.lockstep:
                return

    def on_tare(self, _request: Trigger.Request | None, _response: Trigger.Response) -> Trigger.Response:
        response = tare_wrench(self.sensing, self.model, self.plant.measure(), self.params["sensor.mounting_angle"])
        self.get_logger().info(f"{TARE_SERVICE}: {response.message}")
        return response

    def publish_sample(self, repeat: bool = False) -> bool:
        """Sample k: the joint state and the wrench (under the torque still held) that arrive now
        through the sensor chain, then /clock; whether both came, i.e. a command can answer it.
        ``repeat``: sample k once more (not counted in the figures, the wait goes on)."""
        ns = self.sample * self.period_ns
        measured = self.plant.measure()
        reading = sensor_reading(
            self.model, measured.position, measured.contact_force, self.params["sensor.mounting_angle"]
        )
        state = self.sensing.sample_state(ns, measured.position, measured.velocity, measured.applied_torque)
        wrench = self.sensing.sample_wrench(ns, reading)
        if not repeat:
            self.published_wall.append(time.monotonic())
        # what the controller waits for first; /clock (for the trajectory's preview) after
        if state is not None:
            self.state_pub.publish(self.state_out.message(state[0], *state[1:]))
        if wrench is not None:
            self.wrench_pub.publish(self.wrench_out.message(*wrench))
        self.clock_pub.publish(self.clock_out.message(ns))
        self.awaiting_command = state is not None and wrench is not None
        if repeat:
            return self.awaiting_command
        self.waiting_since = time.monotonic()
        t = ns * 1e-9
        if t - self.last_progress >= self.params["progress_period"] - 1e-9:
            self.last_progress = t
            total = f" / {self.stop_sample * self.period_ns * 1e-9:.2f}" if self.stop_sample else ""
            self.get_logger().info(f"sim time {t:.2f}{total} s")
        return self.awaiting_command

    def while_waiting(self) -> None:
        """No command yet: repeat the current /clock (lockstep) or the whole sample (real time, brakes
        on), and give up after command_timeout.

        A node whose /clock subscription matched after this sample's clock was sent (rclpy's
        own time-source readers make the subscriber count ambiguous) learns the time from
        the repetition instead of waiting forever for a clock that would never come.
        """
        waited = time.monotonic() - self.waiting_since
        if not self.awaiting_command or waited < CLOCK_REPEAT_PERIOD:
            return
        if self.braked:  # real time, before the first command: the whole sample again
            self.publish_sample(repeat=True)
        else:
            self.clock_pub.publish(self.clock_out.message(self.sample * self.period_ns))
        if waited > self.params["command_timeout"]:
            self.request_exit(
                1,
                f"no command for sample {self.sample} (t = {self.sample * self.period_ns * 1e-9:.3f} s) "
                f"within {self.params['command_timeout']} s",
            )

    def close(self) -> None:
        """Write the real-time figures (latency, period jitter) where asked."""
        if self.driver is not None:
            self.driver.close()
            return
        path = self.params["stats_output"]
        if not path or len(self.published_wall) < 3:
            return
        periods = np.diff(self.published_wall)
        latencies = np.array(self.latencies)
        stats = {
            "mode": self.params["mode"],
            "samples": len(self.published_wall),
            **_spread("period", periods),
            "period_std_s": float(np.std(periods)),
            **_spread("latency", latencies, maximum=False),
            "commands_refused": self.refusals.total,
            **{f"commands_refused.{kind}": n for kind, n in self.refusals.kinds.items()},
            "command_loss_events": self.watchdog.loss_events,
            "wall_time_s": self.published_wall[-1] - self.published_wall[0],
            "simulated_time_s": (len(self.published_wall) - 1) * self.period_ns * 1e-9,
        }
        Path(path).write_text(json.dumps(stats, indent=2) + "\n")


class FreeRunningDriver:
    """The simulator as a free-running robot driver, on the node it is given (mode free_running).

    A steady-clock timer at the physics period follows the wall clock on a grid of physics
    ticks. The plant is integrated up to each tick at which a sensor samples, in stretches
    of constant torque (the newest command from the first plant sample after its arrival, or
    the command-loss action); the sensors due there publish, stamped with that tick's time:
    system time at the start plus physics time, or with driver.publish_clock physics time
    from 0 (and /clock with each joint state).
    """

    def __init__(self, node: StoppableNode, params: dict) -> None:
        self.node = node
        self.params = params
        self.logger = node.get_logger()
        self.model = build_model(params)
        self.surface = build_surface(params)
        self.sensing = build_sensing(params, self.model, self.surface)
        rate = params["driver.physics_rate"]
        self.tick_ns = rate_period_ns(rate)
        # the plant's own sample: a fine grid on which commands take effect (the physics ticks pace the
        # sensors); the controller's sample_time plays no part here
        grid = 1.0 / (rate * COMMAND_GRID)
        plant_params = {**params, "sample_time": grid}
        if params["engine"] == "mujoco" and params["mujoco.timestep"] > grid:
            # MuJoCo steps at most once per grid sample: the command grid is its physics step here
            plant_params["mujoco.timestep"] = grid
            self.logger.info(f"MuJoCo steps at the driver's command grid, {grid * 1e3:.3g} ms")
        self.plant = build_plant(plant_params, self.model, self.surface)
        self.joints = params["joints"]
        self.motion_names = params["task.motion_coordinates"]
        self.constraint_count = len(params["task.constraint_coordinates"])
        self.truth_names = [
            *(f"motion.{name}" for name in self.motion_names),
            *(f"normal_force.{name}" for name in params["task.constraint_coordinates"]),
            *(f"torque.{joint}" for joint in self.joints),
        ]
        state_rng, wrench_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(params["driver.seed"]).spawn(2)
        )
        self.state_schedule = SensorSchedule(
            rate_period_ns(params["driver.joint_state_rate"]),
            self.tick_ns,
            round(params["driver.joint_state_jitter"] * 1e9),
            state_rng,
        )
        self.wrench_schedule = SensorSchedule(
            rate_period_ns(params["driver.wrench_rate"]),
            self.tick_ns,
            round(params["driver.wrench_jitter"] * 1e9),
            wrench_rng,
        )
        self.pacer = PhysicsPacer(self.tick_ns, max(1, math.ceil(MAX_CATCH_UP * 1e9 / self.tick_ns)))
        self.watchdog = CommandWatchdog(
            self.plant.torque, round(params["driver.command_timeout"] * 1e9), params["driver.on_command_loss"]
        )
        self.stop_tick = round(params["stop_time"] * 1e9 / self.tick_ns) if params["stop_time"] > 0 else None
        qos = interface.LOOP_QOS
        self.clock_pub = (
            node.create_publisher(interface.Clock, interface.CLOCK_TOPIC, qos)
            if params["driver.publish_clock"]
            else None
        )
        self.state_pub = node.create_publisher(interface.JointState, interface.JOINT_STATES_TOPIC, qos)
        self.wrench_pub = node.create_publisher(interface.WrenchStamped, interface.WRENCH_TOPIC, qos)
        self.truth_pub = node.create_publisher(interface.JointState, GROUND_TRUTH_TOPIC, qos)
        self.clock_out = interface.ClockOut()
        self.state_out = interface.JointStateOut(self.joints)
        self.wrench_out = interface.WrenchOut(params["sensor.frame_id"])
        self.truth_out = interface.NamedValuesOut(self.truth_names)
        self.command_sub = node.create_subscription(Float64MultiArray, interface.COMMAND_TOPIC, self.on_command, qos)
        node.create_service(Trigger, TARE_SERVICE, self.on_tare)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.epoch_ns = 0
        self.started_wall = time.monotonic_ns()
        self.running = False
        self.last_progress = -np.inf
        self.counts = {"states": 0, "wrenches": 0, "commands": 0, "commands_rejected": 0, "integration_steps": 0}
        self.effort_limits = np.array(params["effort_limits"])
        self.refusals = CommandRefusals(self.logger)
        self.pending_commands: deque[tuple[int, np.ndarray]] = deque()
        self.held: deque[tuple[int, bool, bool, PlantMeasurement]] = deque()  # computed ahead of their tick
        self.skipped_since_warning = 0
        self.last_skip_warning = -np.inf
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
            f"free_running mode: physics {rate} Hz, joint states {params['driver.joint_state_rate']} Hz, "
            f"wrench {params['driver.wrench_rate']} Hz, jitter {params['driver.joint_state_jitter']} / "
            f"{params['driver.wrench_jitter']} s, {base}; "
            f"on command loss ({params['driver.command_timeout']} s): {params['driver.on_command_loss']}; "
            f"waiting for {params['required_state_subscribers']} / {params['required_wrench_subscribers']} "
            "subscriber(s) on joint states / wrench"
        )

    # -------------------------------------------------------------------------- start-up
    def missing_peers(self) -> list[str]:
        """A real driver waits for no command publisher and no /clock reader: only the sensor outputs count."""
        return missing_sensor_subscribers(self.params, self.state_pub, self.wrench_pub)

    def wait_for_graph(self) -> None:
        missing = self.missing_peers()
        if missing:
            if (time.monotonic_ns() - self.started_wall) * 1e-9 > self.params["startup_timeout"]:
                self.node.request_exit(
                    1, f"graph not ready after {self.params['startup_timeout']} s: {'; '.join(missing)}"
                )
            return
        self.ready_timer.cancel()
        self.logger.info("graph ready: starting at t = 0")
        self.raise_priority()
        self.running = True
        self.cpu_start = time.process_time()
        # The timer fires at its creation time plus whole periods, never before: with the ticks'
        # origin a little before that, each callback finds its tick just reached, so a sample is
        # published at its tick rather than a period later.
        self.node.create_timer(self.tick_ns * 1e-9, self.on_tick, clock=self.steady)
        self.run_started_wall = time.monotonic_ns() - self.tick_ns // TIMER_PHASE_MARGIN
        self.epoch_ns = 0 if self.clock_pub else time.time_ns() - self.tick_ns // TIMER_PHASE_MARGIN
        self.pacer.start(self.run_started_wall)
        if self.params["sensing.tare_at_start"]:
            self.logger.info(f"sensing.tare_at_start: {self.on_tare(None, Trigger.Response()).message}")
        self.publish(*self.take(0))

    def raise_priority(self) -> None:
        """driver.nice: a real robot's control loop has a computer of its own; this one gets the CPU first."""
        change = self.params["driver.nice"]
        if change == 0:
            return
        try:
            niceness = os.nice(change)
        except OSError as error:
            self.logger.warning(f"could not change the driver's niceness by {change} ({error}): it runs as it is")
            return
        self.logger.info(f"driver niceness {niceness} (driver.nice = {change})")

    def on_tare(self, _request: Trigger.Request | None, _response: Trigger.Response) -> Trigger.Response:
        response = tare_wrench(self.sensing, self.model, self.plant.measure(), self.params["sensor.mounting_angle"])
        self.logger.info(f"{TARE_SERVICE}: {response.message}")
        return response

    # ----------------------------------------------------------------------- the loop
    def on_command(self, msg: Float64MultiArray) -> None:
        """A command, applied from the first plant sample at or after now; a malformed one is refused
        (counted and logged; the robot goes on with what it applies), as a driver's safety layer does."""
        now = time.monotonic_ns()
        try:
            torque = check_command(msg.data, len(self.joints), self.effort_limits)
        except RejectedInputError as error:
            self.counts["commands_rejected"] += 1
            self.refusals.refuse(error)
            return
        self.counts["commands"] += 1
        if self.keep_stats and self.running:
            self.command_walls.append(now)
        self.pending_commands.append((now, torque))

    def on_tick(self) -> None:
        """Integrate up to each sensor sample the wall clock has reached, and publish it.

        Between two samples the plant is stepped once per stretch of constant torque: a command
        takes effect at the first plant sample (COMMAND_GRID to a physics tick) at or after its
        arrival, never earlier, and a command loss when its timeout runs out. A tick with no
        sample due only takes the commands that have come.
        """
        if not self.running:
            return
        self.take_commands()
        now = time.monotonic_ns()
        steps, skipped = self.pacer.due(now)
        if skipped:
            self.note_skipped(skipped, now)
        reached = self.pacer.tick
        while self.held and self.held[0][0] <= reached:
            self.publish(*self.held.popleft())
        # The torque up to tick reached + 1 is known now (a command arriving later acts from
        # there on), so the sample of that tick is computed ahead and published when it is due.
        while not self.held:
            event = min(self.state_schedule.next_tick, self.wrench_schedule.next_tick)
            if event > reached + 1 or (self.stop_tick is not None and event > self.stop_tick):
                break
            if not self.advance_to(event):
                return
            sample = self.take(event)
            if event <= reached:
                self.publish(*sample)
            else:
                self.held.append(sample)
        if self.stop_tick is not None and reached >= self.stop_tick and not self.held:
            self.stop(0, f"simulated {self.stop_tick * self.tick_ns * 1e-9:.3f} s: done")
            return
        if self.keep_stats:
            self.tick_walls.append(now)
            self.tick_costs.append(time.monotonic_ns() - now)
            self.tick_steps.append(steps)

    def take_commands(self) -> None:
        """Commands waiting in the subscription, taken here rather than behind queued timer events."""
        with self.command_sub.handle:
            while (taken := self.command_sub.handle.take_message(Float64MultiArray, False)) is not None:
                self.on_command(taken[0])

    def first_sample_at(self, wall_ns: int) -> int:
        """The first plant sample (COMMAND_GRID per physics tick) whose wall time is at or after ``wall_ns``."""
        return -((self.pacer.origin_ns - wall_ns) * COMMAND_GRID // self.tick_ns)

    def advance_to(self, tick: int) -> bool:
        """Step the plant to ``tick`` in stretches of constant torque; False if the plant stopped the run."""
        target = tick * COMMAND_GRID
        while self.plant.samples < target:
            start = self.plant.samples
            start_wall = self.pacer.origin_ns + start * self.tick_ns // COMMAND_GRID
            while self.pending_commands and self.pending_commands[0][0] <= start_wall:
                arrival, command = self.pending_commands.popleft()
                gap = self.watchdog.receive(command, arrival)
                if gap is not None:
                    self.logger.warning(f"commands resumed after {gap * 1e-9:.3f} s without one")
            torque, lost = self.watchdog.torque(start_wall)
            if lost:
                self.logger.warning(command_loss(self.params, self.watchdog, torque))
            end = target
            if self.pending_commands:
                end = min(end, self.first_sample_at(self.pending_commands[0][0]))
            loss = self.watchdog.loss_ns()
            if loss is not None:
                end = min(end, self.first_sample_at(loss + 1))
            try:
                self.plant.step(torque, max(1, end - start))
            except (PlantFaultError, SingularJacobianError) as fault:
                self.stop(PLANT_STOPPED, f"the simulated plant stopped the run: {fault}")
                return False
            self.counts["integration_steps"] += 1
        return True

    def note_skipped(self, skipped: int, now: int) -> None:
        self.skipped_since_warning += skipped
        if (now - self.last_skip_warning) * 1e-9 >= SKIP_WARNING_PERIOD:
            self.logger.warning(
                f"fell behind the wall clock: skipped {self.skipped_since_warning} physics step(s) "
                f"({self.skipped_since_warning * self.tick_ns * 1e-9:.3f} s; {self.pacer.skipped} in all), "
                "simulated time slips"
            )
            self.last_skip_warning = now
            self.skipped_since_warning = 0

    def take(self, tick: int) -> tuple[int, bool, bool, PlantMeasurement]:
        """What the sensors due at this physics tick (the plant's current one) measure."""
        return tick, self.state_schedule.due(tick), self.wrench_schedule.due(tick), self.plant.measure()

    def publish(self, tick: int, state_due: bool, wrench_due: bool, measured: PlantMeasurement) -> None:
        """The samples of one physics tick, stamped with its time: the wrench before the joint state,
        which is what the controller computes on (so it finds this tick's wrench already there)."""
        sim_ns = tick * self.tick_ns
        ns = self.epoch_ns + sim_ns
        if self.clock_pub is not None and state_due:  # /clock at the joint-state rate: a wrench may be ahead
            self.clock_pub.publish(self.clock_out.message(sim_ns))
        if wrench_due:
            reading = sensor_reading(
                self.model, measured.position, measured.contact_force, self.params["sensor.mounting_angle"]
            )
            wrench = self.sensing.sample_wrench(ns, reading)  # through the sensor chain: may be late or lost
            if wrench is not None:
                self.wrench_pub.publish(self.wrench_out.message(*wrench))
                self.counts["wrenches"] += 1
        if state_due:
            wall = time.monotonic_ns()
            state = self.sensing.sample_state(ns, measured.position, measured.velocity, measured.applied_torque)
            if state is not None:
                self.state_pub.publish(self.state_out.message(state[0], *state[1:]))
                self.counts["states"] += 1
                if self.keep_stats:
                    self.state_stamps.append(state[0])
                    self.state_walls.append(wall)
            x = self.model.forward_kinematics(measured.position)
            motion = self.surface.task_coordinates(x)[self.constraint_count :]
            self.truth_pub.publish(
                self.truth_out.message(ns, [*motion, *measured.normal_force, *measured.applied_torque])
            )
        t = sim_ns * 1e-9
        if t - self.last_progress >= self.params["progress_period"] - 1e-9:
            self.last_progress = t
            total = f" / {self.stop_tick * self.tick_ns * 1e-9:.2f}" if self.stop_tick else ""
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
            **{f"commands_refused.{kind}": n for kind, n in self.refusals.kinds.items()},
            "command_loss_events": self.watchdog.loss_events,
            "physics_steps_skipped": self.pacer.skipped,
            "simulated_time_s": self.plant.samples * self.tick_ns / COMMAND_GRID * 1e-9,
            "wall_time_s": (self.wall_end - self.run_started_wall) * 1e-9 if self.wall_end else 0.0,
            "cpu_time_s": self.cpu_end - self.cpu_start,
        }
        stats.update(_spread("state_stamp_interval", np.diff(np.array(self.state_stamps)) * 1e-9))
        stats.update(_spread("tick_interval", np.diff(np.array(self.tick_walls)) * 1e-9))
        stats.update(_spread("tick_duration", np.array(self.tick_costs) * 1e-9))
        steps = np.array(self.tick_steps)
        stats["steps_per_tick_max"] = int(steps.max()) if steps.size else None
        stats["ticks_with_catch_up_fraction"] = float(np.mean(steps > 1)) if steps.size else None
        states, commands = np.array(self.state_walls), np.array(self.command_walls)
        following = np.searchsorted(commands, states, side="right")  # first command after each state
        answered = following < commands.size
        latencies = (commands[following[answered]] - states[answered]) * 1e-9
        stats.update(_spread("state_to_command_latency", latencies, maximum=False))
        fraction = None
        if states.size > 1:
            fraction = 0.0
            if commands.size:
                first = commands[np.minimum(following[:-1], commands.size - 1)]
                fraction = float(np.mean(answered[:-1] & (first < states[1:])))
        stats["states_answered_before_next_fraction"] = fraction
        Path(path).write_text(json.dumps(stats, indent=2) + "\n")


def _spread(name: str, values: np.ndarray, maximum: bool = True) -> dict[str, float | None]:
    """Median, p99 (and max) of a series as stats_output keys, None where it is empty."""
    keys = ("median", "p99", "max") if maximum else ("median", "p99")
    figures = spread(values)
    return {f"{name}_{key}_s": figures[key] for key in keys}


def main(argv: list[str] | None = None) -> int:
    return run_node(PlantSimNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
