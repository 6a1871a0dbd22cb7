"""What the node code adds per message on top of the transport (prints, asserts nothing).

    .venv/bin/python benchmarks/bench_messages.py

For each message a node sends every sample, and the trajectory's /reference horizon (every
0.5 s): building a new message (a generated message's constructor, as the nodes did before)
against refilling the publisher's one message (the interface's ``*Out`` classes, what they do
now); a clock read as ``clock.now().nanoseconds`` against node_runtime.clock_ns; and, for
scale, ``publish()`` of each message to a subscriber in the same process (the transport) and
one MCAP record written by the recorder. Then the sums per lockstep sample and node. Best of
5 repeats, µs per call.
"""

from __future__ import annotations

import os
import random
import tempfile
import timeit
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from adaptive_force_control.trajectories.reference_trajectory import SampledTrajectory
from adaptive_force_control_ros import interface
from adaptive_force_control_ros.bags.mcap_checkpoint_writer import CheckpointingMcapWriter
from adaptive_force_control_ros.nodes.node_runtime import clock_ns

CALLS = 20_000
JOINTS = ["joint1", "joint2"]
ESTIMATE_NAMES = ["beta_1", "beta_2", "beta_3", "mu.r_f"]
SIGNAL_NAMES = [f"signal_{i}" for i in range(21)]  # the baseline's ~/signals has 21 entries


def per_call_us(function: Callable[[], object], calls: int = CALLS) -> float:
    return min(timeit.repeat(function, number=calls, repeat=5)) / calls * 1e6


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def new_joint_state(ns: int, position: np.ndarray, velocity: np.ndarray, effort: np.ndarray) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp(ns)
    msg.name = list(JOINTS)
    msg.position, msg.velocity, msg.effort = position.tolist(), velocity.tolist(), effort.tolist()
    return msg


def new_wrench(ns: int, force: np.ndarray) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = "tool0"
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = [float(v) for v in force] + [0.0]
    return msg


def new_named_values(ns: int, names: list[str], values: list[float]) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp(ns)
    msg.name = list(names)
    msg.position = [float(v) for v in values]
    return msg


def new_reference(trajectory: SampledTrajectory) -> JointTrajectory:
    msg = JointTrajectory()
    msg.header.stamp = stamp(trajectory.start_ns)
    msg.joint_names = ["r_f", "r_p"]
    points = []
    for i, t_ns in enumerate(trajectory.times_ns):
        point = JointTrajectoryPoint()
        point.positions = [0.0, *trajectory.motion[i].tolist()]
        point.velocities = [0.0, *trajectory.motion_velocity[i].tolist()]
        point.accelerations = [0.0, *trajectory.motion_acceleration[i].tolist()]
        point.effort = [*trajectory.normal_force[i].tolist(), 0.0]
        offset = t_ns - trajectory.start_ns
        point.time_from_start = Duration(sec=offset // 1_000_000_000, nanosec=offset % 1_000_000_000)
        points.append(point)
    msg.points = points
    return msg


def reference_figures() -> None:
    """/reference: a horizon of 201 points (1 s), every 0.5 s, from the trajectory node."""
    times = tuple(range(0, 201 * 5_000_000, 5_000_000))
    column = np.linspace(-0.2, 0.0, len(times))[:, None]
    trajectory = SampledTrajectory(0, times, column, column, column, column - 15.0)
    out = interface.ReferenceOut(["r_f"], ["r_p"])
    before = per_call_us(lambda: new_reference(trajectory), calls=200)
    after = per_call_us(lambda: out.message(trajectory), calls=200)
    print(f"  {'/reference (201 points)':30s} {'trajectory':20s} {before:6.0f} -> {after:5.0f}   (every 0.5 s)")


def main() -> None:
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 101)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init()
    node = rclpy.create_node("bench_messages")
    q, f = np.array([0.1, -0.2]), np.array([1.5, -15.0])
    estimates, signals = [0.2, 0.3, 3.0, 0.1], list(np.linspace(-1.0, 1.0, len(SIGNAL_NAMES)))
    outs = {
        "clock": interface.ClockOut(),
        "state": interface.JointStateOut(JOINTS),
        "wrench": interface.WrenchOut("tool0"),
        "estimates": interface.NamedValuesOut(ESTIMATE_NAMES),
        "signals": interface.NamedValuesOut(SIGNAL_NAMES),
        "command": interface.CommandOut(),
    }
    # (message, publishing node, new message, refilled message)
    cases = [
        ("/clock", "plant_sim", lambda: Clock(clock=stamp(12_345_000)), lambda: outs["clock"].message(12_345_000)),
        (
            "/joint_states",
            "plant_sim",
            lambda: new_joint_state(12_345_000, q, q, q),
            lambda: outs["state"].message(12_345_000, q, q, q),
        ),
        (
            "/ft_sensor/wrench",
            "plant_sim",
            lambda: new_wrench(12_345_000, f),
            lambda: outs["wrench"].message(12_345_000, f),
        ),
        (
            "~/estimates",
            "adaptive_controller",
            lambda: new_named_values(12_345_000, ESTIMATE_NAMES, estimates),
            lambda: outs["estimates"].message(12_345_000, estimates),
        ),
        (
            "~/signals",
            "adaptive_controller",
            lambda: new_named_values(12_345_000, SIGNAL_NAMES, signals),
            lambda: outs["signals"].message(12_345_000, signals),
        ),
        (
            "/effort_controller/commands",
            "adaptive_controller",
            lambda: Float64MultiArray(data=q.tolist()),
            lambda: outs["command"].message(q),
        ),
    ]
    print("message construction, µs per message: new message -> refilled one (publish() to a local subscriber)")
    totals: dict[str, list[float]] = {}
    for index, (topic, owner, new, refill) in enumerate(cases):
        before, after = per_call_us(new), per_call_us(refill)
        message = refill()
        publisher = node.create_publisher(type(message), f"/bench_{index}", interface.LOOP_QOS)
        node.create_subscription(type(message), f"/bench_{index}", lambda _: None, interface.LOOP_QOS)
        publish = per_call_us(lambda p=publisher, m=message: p.publish(m), calls=5_000)
        print(f"  {topic:30s} {owner:20s} {before:6.2f} -> {after:5.2f}   ({publish:5.1f})")
        totals.setdefault(owner, [0.0, 0.0])
        totals[owner][0] += before
        totals[owner][1] += after
    reference_figures()
    clock = node.get_clock()
    now_before, now_after = per_call_us(lambda: clock.now().nanoseconds), per_call_us(lambda: clock_ns(clock))
    print(f"clock read, µs: clock.now().nanoseconds {now_before:.2f} -> clock_ns {now_after:.2f}")
    reads = {"adaptive_controller": 3, "trajectory": 1, "recorder": 6}  # per lockstep sample
    for owner, count in reads.items():
        totals.setdefault(owner, [0.0, 0.0])
        totals[owner][0] += count * now_before
        totals[owner][1] += count * now_after
    with tempfile.TemporaryDirectory() as folder:
        writer = CheckpointingMcapWriter(Path(folder) / "bench.mcap", library="bench", chunk_seconds=1e9)
        channel = writer.register_channel("/bench", "cdr", 0)
        data = bytes(120)
        record = per_call_us(lambda: writer.add_message(channel, 1, data))
        writer.close()
    print(f"recorder: one MCAP message record (add_message, 120 bytes) {record:.2f} µs, 6 per sample")
    print("per lockstep sample, node code on top of the transport (messages and clock reads), µs:")
    for owner, (before, after) in totals.items():
        print(f"  {owner:20s} {before:6.1f} -> {after:5.1f}")
    print(f"  {'all':20s} {sum(t[0] for t in totals.values()):6.1f} -> {sum(t[1] for t in totals.values()):5.1f}")
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
