"""Throughput and timing of the bag player (prints, asserts nothing).

    .venv/bin/python benchmarks/bench_player.py [--seconds 10] [--keep DIR]

Synthesizes a lockstep-like bag with our CheckpointingMcapWriter: ``--seconds`` of 200 Hz
/joint_states (2 joints), /ft_sensor/wrench and /adaptive_controller/signals (a JointState of
the controller's 21 signal names), stamped like the simulator's, with the recorder's QoS
metadata. Then, each on its own ROS domain (localhost only), it plays the bag:

- at ``--rate 0`` into a counting subscriber in this process, and into our recorder;
- at ``--rate 1`` (the first 3 s) into the counting subscriber: lateness behind schedule;
- in lockstep (``--answer-topic``) with an answerer in this process that replies to each
  joint state at once: round trips per second.

and prints the player's own summary figures (messages/s, x real time, lateness) with what
arrived.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / "adaptive_force_control"), str(ROOT / "src" / "adaptive_force_control_ros")]

import rclpy  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from adaptive_force_control_ros.bags.mcap_checkpoint_writer import CheckpointingMcapWriter  # noqa: E402
from adaptive_force_control_ros.bags.message_definitions import full_message_definition  # noqa: E402
from adaptive_force_control_ros.bags.recorder_node import offered_qos_profiles_yaml  # noqa: E402
from adaptive_force_control_ros.interface.messages import LOOP_QOS, to_stamp  # noqa: E402

PERIOD_NS = 5_000_000
SIGNAL_NAMES = [f"signal_{index}.r_f" for index in range(21)]
TOPICS = {
    "/joint_states": JointState,
    "/ft_sensor/wrench": WrenchStamped,
    "/adaptive_controller/signals": JointState,
}
SUMMARY = re.compile(r"played (\d+) messages .* in ([0-9.]+) s of wall time .*: (\d+) messages/s, ([0-9.]+)x real time")


def write_bag(path: Path, seconds: float) -> int:
    """The synthetic bag; its message count."""
    samples = round(seconds * 1e9 / PERIOD_NS) + 1
    with CheckpointingMcapWriter(path) as writer:
        channels = {}
        schemas: dict[str, int] = {}
        for topic, msg_type in TOPICS.items():
            name = f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"
            if name not in schemas:
                schemas[name] = writer.register_schema(name, "ros2msg", full_message_definition(name).encode())
            metadata = {"offered_qos_profiles": offered_qos_profiles_yaml([LOOP_QOS])}
            channels[topic] = writer.register_channel(topic, "cdr", schemas[name], metadata)
        for sample in range(samples):
            ns = 1_000_000_000 + sample * PERIOD_NS
            state = JointState(name=["joint1", "joint2"], position=[0.7, -0.9], velocity=[0.1, 0.2], effort=[1.0, 2.0])
            state.header.stamp = to_stamp(ns)
            wrench = WrenchStamped()
            wrench.header.stamp, wrench.header.frame_id = to_stamp(ns), "tool0"
            wrench.wrench.force.x, wrench.wrench.force.y = -15.0, 0.3
            signals = JointState(name=SIGNAL_NAMES, position=[0.001 * sample] * len(SIGNAL_NAMES))
            signals.header.stamp = to_stamp(ns)
            for topic, message in (("/joint_states", state), ("/ft_sensor/wrench", wrench)):
                writer.add_message(channels[topic], ns, serialize_message(message))
            writer.add_message(channels["/adaptive_controller/signals"], ns + 100_000, serialize_message(signals))
    return samples * len(TOPICS)


class InProcess:
    """A node of this process on ``domain``: counts what arrives, optionally answers each joint state."""

    def __init__(self, domain: int, answer: bool = False):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("bench_player_listener", context=self.context)
        self.counts = dict.fromkeys(TOPICS, 0)
        self.answer = self.node.create_publisher(Float64MultiArray, "/effort_controller/commands", LOOP_QOS)
        self._answer_bytes = serialize_message(Float64MultiArray(data=[0.0, 0.0]))
        self._answering = answer
        for topic, msg_type in TOPICS.items():
            self.node.create_subscription(msg_type, topic, partial(self._on, topic), QoSProfile(depth=1000), raw=True)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on(self, topic: str, _: bytes) -> None:
        self.counts[topic] += 1
        if self._answering and topic == "/joint_states":
            self.answer.publish(self._answer_bytes)

    def spin_while(self, process: subprocess.Popen) -> None:
        while process.poll() is None:
            self.executor.spin_once(timeout_sec=0.01)
        settle = time.monotonic() + 0.3
        while time.monotonic() < settle:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def environment() -> dict[str, str]:
    return {
        **os.environ,
        "ROS_DOMAIN_ID": str(random.randint(1, 101)),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "AMENT_PREFIX_PATH": os.environ.get("AMENT_PREFIX_PATH", sys.prefix),
        "PYTHONUNBUFFERED": "1",
    }


def player(bag: Path, args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    command = [sys.executable, "-m", "adaptive_force_control_ros.replay.player_node", str(bag), *args]
    return subprocess.Popen(command, env=env, stdout=log.open("w"), stderr=subprocess.STDOUT)


def summary(log: Path) -> str:
    lines = [line.split("]: ", 1)[-1] for line in log.read_text().splitlines() if "]: played " in line]
    return lines[-1] if lines else f"no summary; see {log}"


def figures(log: Path) -> str:
    match = SUMMARY.search(summary(log))
    if match is None:
        return summary(log)
    return f"{int(match[3]):>6} messages/s, {float(match[4]):6.2f}x real time ({match[1]} messages in {match[2]} s)"


def into_listener(bag: Path, args: list[str], log: Path, answer: bool = False) -> dict[str, int]:
    env = environment()
    listener = InProcess(int(env["ROS_DOMAIN_ID"]), answer=answer)
    try:
        listener.spin_while(player(bag, [*args, "--wait-for-subscribers", "1", "--no-clock"], env, log))
        return dict(listener.counts)
    finally:
        listener.close()


def into_recorder(bag: Path, out: Path, log: Path) -> dict[str, int]:
    env = environment()
    recorded = out / "recorded.mcap"
    command = [
        sys.executable,
        "-m",
        "adaptive_force_control_ros.bags.recorder_node",
        "--ros-args",
        "-p",
        f"output:={recorded}",
    ]
    recorder = subprocess.Popen(command, env=env, stdout=(out / "recorder.log").open("w"), stderr=subprocess.STDOUT)
    try:
        args = ["--rate", "0", "--wait-for-subscribers", "1", "--topics", *TOPICS]
        player(bag, args, env, log).wait(timeout=600)
        time.sleep(1.0)
    finally:
        recorder.send_signal(2)
        recorder.wait(timeout=30)
    with recorded.open("rb") as stream:
        summary_record = make_reader(stream).get_summary()
    counts = summary_record.statistics.channel_message_counts
    return {
        channel.topic: counts.get(channel.id, 0)
        for channel in summary_record.channels.values()
        if channel.topic in TOPICS
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="bag length (s)")
    parser.add_argument("--keep", type=Path, help="keep the bag and logs in this folder")
    options = parser.parse_args()
    out = options.keep or Path(tempfile.mkdtemp(prefix="bench_player_"))
    out.mkdir(parents=True, exist_ok=True)
    bag = out / "lockstep_like.mcap"
    total = write_bag(bag, options.seconds)
    print(f"bag: {options.seconds:g} s, {total} messages on {len(TOPICS)} topics at 200 Hz, {bag.stat().st_size} bytes")
    counts = into_listener(bag, ["--rate", "0"], out / "fast.log")
    print(f"--rate 0 into a subscriber:  {figures(out / 'fast.log')}; received {sum(counts.values())} / {total}")
    counts = into_recorder(bag, out, out / "to_recorder.log")
    print(f"--rate 0 into the recorder:  {figures(out / 'to_recorder.log')}; recorded {sum(counts.values())} / {total}")
    counts = into_listener(bag, ["--rate", "1", "--playback-duration", "3"], out / "paced.log")
    paced = summary(out / "paced.log")
    lateness = paced.split("lateness behind schedule: ")[-1] if "lateness" in paced else "none"
    print(f"--rate 1, 3 s:               {figures(out / 'paced.log')}; lateness {lateness}")
    counts = into_listener(bag, ["--answer-topic", "/effort_controller/commands"], out / "lockstep.log", answer=True)
    lockstep = summary(out / "lockstep.log").split("; lockstep: ")[-1]
    print(f"lockstep, instant answers:   {figures(out / 'lockstep.log')}; {lockstep}")
    print(f"bag and logs in {out}")


if __name__ == "__main__":
    main()
