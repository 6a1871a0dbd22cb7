"""What the plant simulator's two drivers share: their interface, their sensor outputs, command checks.

A driver (``sampled_driver``: lockstep and real time; ``free_running_driver``: a robot's
driver on its own clock) owns the core's simulator, creates its publishers, subscriptions and
timers on the node it is given, and publishes what the core hands out. The node picks one by
``mode`` and offers the tare service for both.
"""

from __future__ import annotations

import os
from typing import Protocol

import numpy as np

from adaptive_force_control.control.input_validation import RejectedInputError, check_command
from adaptive_force_control.series_statistics import spread
from adaptive_force_control.simulation.driver_timing import CommandWatchdog
from adaptive_force_control.simulation.sensors import SensorSample, SimulatedSensors
from adaptive_force_control_ros.interface import messages, topic_names
from adaptive_force_control_ros.nodes.log_throttle import LogThrottle
from adaptive_force_control_ros.nodes.node_runtime import StoppableNode
from adaptive_force_control_ros.nodes.realtime_process import set_fifo

#: exit status of a run the simulated plant ended early (contact lost, workspace, singularity)
PLANT_STOPPED = 3
#: wall seconds between two warnings about refused commands (and skipped physics steps)
WARNING_PERIOD = 1.0


class SimulatorDriver(Protocol):
    """The interface of the plant simulator's drivers."""

    sensors: SimulatedSensors

    def close(self) -> None:
        """Write the figures asked for (``stats_output``)."""


class SensorOutputs:
    """The joint-state and wrench publishers of a simulated robot, filled from the sensors' samples."""

    def __init__(self, node: StoppableNode, params: dict):
        qos = messages.LOOP_QOS
        self.params = params
        self.state_pub = node.create_publisher(messages.JointState, topic_names.JOINT_STATES_TOPIC, qos)
        self.wrench_pub = node.create_publisher(messages.WrenchStamped, topic_names.WRENCH_TOPIC, qos)
        self.state_out = messages.JointStateOut(params["joints"])
        self.wrench_out = messages.WrenchOut(params["sensor.frame_id"])

    def publish_state(self, sample: SensorSample) -> bool:
        """The sample's joint state (effort: the torque applied when it was sampled), if it arrived."""
        state = sample.state
        if state is None:
            return False
        self.state_pub.publish(
            self.state_out.message(state.stamp_ns, state.position, state.velocity, state.sampled.applied_torque)
        )
        return True

    def publish_wrench(self, sample: SensorSample) -> bool:
        """The sample's wrench, if it arrived."""
        if sample.wrench is None:
            return False
        self.wrench_pub.publish(self.wrench_out.message(sample.wrench.stamp_ns, sample.wrench.force))
        return True

    def missing_subscribers(self) -> list[str]:
        """What the joint-state and wrench outputs still lack of their required subscribers."""
        missing = []
        for pub, need in (
            (self.state_pub, self.params["required_state_subscribers"]),
            (self.wrench_pub, self.params["required_wrench_subscribers"]),
        ):
            if pub.get_subscription_count() < need:
                missing.append(f"{pub.topic_name} has {pub.get_subscription_count()}/{need} subscribers")
        return missing


class CommandChecks:
    """Every command validated (size, finite, within ``effort_limits``); refusals counted by kind, with a
    warning at most every WARNING_PERIOD: the plant goes on with what it applied."""

    def __init__(self, logger, joint_count: int, effort_limits: list[float]) -> None:
        self.logger = logger
        self.joint_count = joint_count
        self.effort_limits = np.array(effort_limits)
        self.kinds: dict[str, int] = {}
        self.total = 0
        self.throttle = LogThrottle(WARNING_PERIOD)

    def torque(self, msg: messages.Float64MultiArray) -> np.ndarray | None:
        """The command's torque, or None if it was refused."""
        try:
            return check_command(msg.data, self.joint_count, self.effort_limits)
        except RejectedInputError as error:
            self.total += 1
            self.kinds[error.kind] = self.kinds.get(error.kind, 0) + 1
            if self.throttle.allow():
                self.logger.warning(
                    f"refused a command ({error.kind}): {error.reason}; {self.total} refused in all, "
                    "the plant goes on with what it applied"
                )
            return None


def raise_priority(node: StoppableNode, params: dict) -> None:
    """At t = 0 on the wall clock: driver.priority (SCHED_FIFO, every thread), else driver.nice in
    free_running; a refusal is a warning and the simulator runs as it is."""
    logger = node.get_logger()
    if params["driver.priority"] > 0:
        outcome = set_fifo(params["driver.priority"], "the simulator")
        if outcome.state == "refused":
            logger.warning(f"driver.priority: {outcome.detail}")
        else:
            logger.info(f"driver.priority: {outcome.detail}")
        return
    change = params["driver.nice"] if params["mode"] == "free_running" else 0
    if change == 0:
        return
    try:
        niceness = os.nice(change)
    except OSError as error:
        logger.warning(f"could not change the driver's niceness by {change} ({error}): it runs as it is")
        return
    logger.info(f"driver niceness {niceness} (driver.nice = {change})")


def command_loss(params: dict, watchdog: CommandWatchdog, torque: np.ndarray) -> str:
    """What the simulator does now that its command is lost, in a sentence."""
    action = (
        "applying zero torque"
        if watchdog.action == "zero"
        else f"holding the last torque {np.round(torque, 6).tolist()}"
    )
    return f"no command for {params['driver.command_timeout']} s: {action}"


def spread_figures(name: str, values: np.ndarray, maximum: bool = True) -> dict[str, float | None]:
    """Median, p99 (and max) of a series as stats_output keys, None where it is empty."""
    keys = ("median", "p99", "max") if maximum else ("median", "p99")
    figures = spread(values)
    return {f"{name}_{key}_s": figures[key] for key in keys}
