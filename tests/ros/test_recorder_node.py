"""The recorder node as a process: records every topic (also late ones), finishes on SIGINT, survives SIGKILL.

Every test runs the recorder in its own random ROS domain limited to localhost; the test
process publishes with rclpy in the same domain.
"""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import rclpy
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSDurabilityPolicy, QoSProfile
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time
from rosbags.highlevel import AnyReader
from rosbags.rosbag2.metadata import parse_qos
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from adaptive_force_control.configuration.parameters import read_parameter_file
from adaptive_force_control_ros.bags.bag_parameters import parameter_file_text, recorded_parameters
from adaptive_force_control_ros.bags.recorder_node import RecorderNode, offered_qos_profiles_yaml
from support.polling import poll_until
from support.ros_processes import random_domain

MATCH_TIMEOUT = 15.0
MESSAGES_PER_TOPIC = 40


@pytest.fixture
def domain_id(monkeypatch: pytest.MonkeyPatch) -> int:
    """A random ROS domain for this test; discovery limited to this machine (also for this process)."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return random_domain()


def recorder_command(output: Path | None, *parameters: str) -> list[str]:
    """The command line that runs the recorder module with ``output`` and extra ``name:=value`` parameters."""
    arguments = [sys.executable, "-m", "adaptive_force_control_ros.bags.recorder_node", "--ros-args"]
    for parameter in ([f"output:={output}"] if output is not None else []) + list(parameters):
        arguments += ["-p", parameter]
    return arguments


def recorder_env(domain: int) -> dict[str, str]:
    """The recorder's environment: this venv as ament prefix, an isolated local domain."""
    return {
        **os.environ,
        "AMENT_PREFIX_PATH": os.environ.get("AMENT_PREFIX_PATH", str(Path(sys.prefix))),
        "ROS_DOMAIN_ID": str(domain),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }


@contextmanager
def running_recorder(domain: int, output: Path, log: Path, *parameters: str) -> Iterator[subprocess.Popen]:
    """The recorder as a child process (output to ``log``), killed on the way out if still running."""
    with log.open("w") as log_file:
        recorder = subprocess.Popen(
            recorder_command(output, *parameters), env=recorder_env(domain), stdout=log_file, stderr=subprocess.STDOUT
        )
        try:
            yield recorder
        finally:
            if recorder.poll() is None:
                recorder.kill()
                recorder.wait(timeout=10)


@contextmanager
def publisher_node(domain: int) -> Iterator[Node]:
    """An rclpy node of this test process in ``domain``, shut down on the way out."""
    context = Context()
    rclpy.init(context=context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("recorder_test_publisher", context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def wait_for_subscriber(publisher: Publisher, subscriptions: int = 1) -> None:
    """Wait until the recorder's ``subscriptions`` have matched ``publisher``."""
    poll_until(
        lambda: publisher.get_subscription_count() >= subscriptions,
        f"the recorder to subscribe to {publisher.topic_name}",
        MATCH_TIMEOUT,
        period=0.02,
    )


def recorded_counts(path: Path) -> dict[str, int]:
    """Messages per topic in the file as it is now (empty before the recorder made it, and while a read
    races its tail rewrite)."""
    try:
        with path.open("rb") as stream:
            summary = make_reader(stream).get_summary()
    except (FileNotFoundError, McapError, ValueError, struct.error):
        return {}
    assert summary is not None and summary.statistics is not None
    counts = summary.statistics.channel_message_counts
    return {channel.topic: counts.get(channel.id, 0) for channel in summary.channels.values()}


def read_topics(path: Path, topics: set[str]) -> dict[str, list[tuple[int, Any]]]:
    """(log_time, message) per topic via rosbags' AnyReader, after checking mcap-ros2 decodes the same count."""
    with AnyReader([path]) as reader:
        connections = [connection for connection in reader.connections if connection.topic in topics]
        messages: dict[str, list[tuple[int, Any]]] = {topic: [] for topic in topics}
        for connection, timestamp, raw in reader.messages(connections=connections):
            messages[connection.topic].append((timestamp, reader.deserialize(raw, connection.msgtype)))
    with path.open("rb") as stream:
        decoded = [
            channel.topic
            for _, channel, _, _ in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=list(topics)
            )
        ]
    assert {topic: decoded.count(topic) for topic in topics} == {topic: len(items) for topic, items in messages.items()}
    return messages


def test_records_early_and_late_topics_and_finishes_on_sigint(tmp_path: Path, domain_id: int) -> None:
    """Two topics (the second created while the recorder runs) are recorded completely, with their QoS."""
    output = tmp_path / "run.mcap"
    with running_recorder(domain_id, output, tmp_path / "recorder.log") as recorder, publisher_node(domain_id) as node:
        text = node.create_publisher(String, "/early_text", QoSProfile(depth=MESSAGES_PER_TOPIC))
        wait_for_subscriber(text)
        latched = QoSProfile(depth=MESSAGES_PER_TOPIC, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
        joints = node.create_publisher(JointState, "/late_joints", latched)
        wait_for_subscriber(joints)
        for index in range(MESSAGES_PER_TOPIC):
            text.publish(String(data=f"text {index}"))
            joints.publish(JointState(name=["q1", "q2"], position=[float(index), -2.0 * index]))
        expected = {"/early_text": MESSAGES_PER_TOPIC, "/late_joints": MESSAGES_PER_TOPIC}
        poll_until(
            lambda: recorded_counts(output).items() >= expected.items(), "all messages in the file", MATCH_TIMEOUT
        )
        recorder.send_signal(signal.SIGINT)
        assert recorder.wait(timeout=15) == 0
    log = (tmp_path / "recorder.log").read_text()
    assert "recording /early_text [std_msgs/msg/String]" in log
    assert "recording /late_joints [sensor_msgs/msg/JointState]" in log
    messages = read_topics(output, set(expected))
    assert [message.data for _, message in messages["/early_text"]] == [
        f"text {index}" for index in range(MESSAGES_PER_TOPIC)
    ]
    assert [list(message.position) for _, message in messages["/late_joints"]] == [
        [float(index), -2.0 * index] for index in range(MESSAGES_PER_TOPIC)
    ]
    with AnyReader([output]) as reader:
        offered = {connection.topic: connection.ext.offered_qos_profiles for connection in reader.connections}
    assert offered["/early_text"][0].durability.name == "VOLATILE"
    assert offered["/late_joints"][0].durability.name == "TRANSIENT_LOCAL"
    assert all(
        profiles[0].reliability.name == "RELIABLE" for profiles in (offered["/early_text"], offered["/late_joints"])
    )


def test_sigkill_loses_at_most_about_a_second(tmp_path: Path, domain_id: int) -> None:
    """Publishing at 100 Hz for 2 s, then SIGKILL: the file opens in every reader and lacks at most ~1 s."""
    output = tmp_path / "killed.mcap"
    rate_hz, duration = 100.0, 2.0
    with (
        running_recorder(domain_id, output, tmp_path / "recorder.log", "chunk_seconds:=0.5") as recorder,
        publisher_node(domain_id) as node,
    ):
        publisher = node.create_publisher(String, "/steady", QoSProfile(depth=1000))
        wait_for_subscriber(publisher)
        published = 0
        start = time.monotonic()
        while time.monotonic() - start < duration:
            publisher.publish(String(data=str(published)))
            published += 1
            time.sleep(max(0.0, start + published / rate_hz - time.monotonic()))
        killed_at = time.time_ns()
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
    assert recorder.returncode == -signal.SIGKILL
    stored = read_topics(output, {"/steady"})["/steady"]
    values = [int(message.data) for _, message in stored]
    assert values == list(range(len(values))), "the file holds a gap-free prefix of what was published"
    lost_seconds = (killed_at - stored[-1][0]) * 1e-9
    print(f"recorder SIGKILL: kept {len(values)} of {published} messages, newest {lost_seconds:.3f} s before the kill")
    assert published - len(values) <= rate_hz * 1.0
    assert lost_seconds < 1.0


def test_in_sim_time_the_log_time_is_the_newest_recorded_clock(tmp_path: Path, domain_id: int) -> None:
    """With use_sim_time a message is logged at the time of the /clock recorded just before it, also when the
    recorder falls behind: the log times follow the order in which the recorder took the messages.

    The recorder is stopped (SIGSTOP) while /clock k and a message k go out for k = 1..N, then let go.
    rclpy's own sim clock keeps only the newest /clock, so the log times would all be N's. The message's
    subscription is older than the recorded /clock's, so its first message is taken before the first
    recorded /clock: it is logged at that /clock, not at rclpy's N, and the log times never go back.
    """
    output = tmp_path / "sim_time.mcap"
    period_ns, count = 5_000_000, 100
    with (
        running_recorder(domain_id, output, tmp_path / "recorder.log", "use_sim_time:=true") as recorder,
        publisher_node(domain_id) as node,
    ):
        text = node.create_publisher(String, "/after_clock", QoSProfile(depth=2 * count))
        wait_for_subscriber(text)
        clock = node.create_publisher(Clock, "/clock", QoSProfile(depth=2 * count))
        wait_for_subscriber(clock, 2)  # rclpy's sim clock and the recording
        recorder.send_signal(signal.SIGSTOP)
        try:
            for index in range(1, count + 1):
                clock.publish(Clock(clock=Time(nanoseconds=index * period_ns).to_msg()))
                text.publish(String(data=str(index)))
        finally:
            recorder.send_signal(signal.SIGCONT)
        expected = {"/clock": count, "/after_clock": count}
        poll_until(
            lambda: recorded_counts(output).items() >= expected.items(), "all messages in the file", MATCH_TIMEOUT
        )
        recorder.send_signal(signal.SIGINT)
        assert recorder.wait(timeout=15) == 0
    read_topics(output, set(expected))  # both readers decode every message
    newest_clock, clocks, logged, file_order = None, [], [], []
    with output.open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=list(expected), log_time_order=False):
            file_order.append(message.log_time)
            if channel.topic == "/clock":
                sec, nanosec = struct.unpack_from("<iI", message.data, 4)
                newest_clock = sec * 10**9 + nanosec
                clocks.append((message.log_time, newest_clock))
            else:
                logged.append((message.log_time, newest_clock))
    assert clocks == [(index * period_ns, index * period_ns) for index in range(1, count + 1)]
    assert len(logged) == count
    assert all(log_time == (period_ns if newest is None else newest) for log_time, newest in logged), logged
    assert file_order == sorted(file_order)


def test_a_message_before_the_first_recorded_clock_is_logged_no_later_than_it(tmp_path: Path, domain_id: int) -> None:
    """rclpy's sim clock can be ahead of the first /clock the recorder records (its subscription is
    rclpy's own, made at start; the recording's comes with discovery and has its own queue): a message
    taken before that first /clock is logged at it, not at rclpy's time, so the log times never go back.

    The recorder runs in this process and its callbacks are called in the order that shows it: rclpy's
    clock takes /clock 10, the recording takes message 1, then /clock 1, then message 2.
    """
    output = tmp_path / "held.mcap"
    period_ns = 5_000_000
    args = ["--ros-args", "-p", f"output:={output}", "-p", "use_sim_time:=true", "-p", "discovery_period:=0.05"]
    rclpy.init(args=args, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    try:
        recorder = RecorderNode()
        peer = Node("recorder_test_publisher")
        peer.create_publisher(Clock, "/clock", 10)
        peer.create_publisher(String, "/after_clock", 10)
        executor = SingleThreadedExecutor()
        executor.add_node(recorder)
        poll_until(
            lambda: {"/clock", "/after_clock"} <= set(recorder._topics),
            "the recorder to subscribe",
            MATCH_TIMEOUT,
            between=lambda: executor.spin_once(timeout_sec=0.05),
        )
        recorded = {topic.subscription for topic in recorder._topics.values()}
        (rclpy_clock,) = [s for s in recorder.subscriptions if s.topic_name == "/clock" and s not in recorded]
        rclpy_clock.callback(Clock(clock=Time(nanoseconds=10 * period_ns).to_msg()))
        assert recorder.get_clock().now().nanoseconds == 10 * period_ns
        recorder._topics["/after_clock"].subscription.callback(serialize_message(String(data="1")))
        clock = serialize_message(Clock(clock=Time(nanoseconds=period_ns).to_msg()))
        recorder._topics["/clock"].subscription.callback(clock)
        recorder._topics["/after_clock"].subscription.callback(serialize_message(String(data="2")))
        recorder.close()
        executor.shutdown()
        peer.destroy_node()
        recorder.destroy_node()
    finally:
        rclpy.shutdown()
    with output.open("rb") as stream:
        reader = make_reader(stream)
        file_order = [
            (channel.topic, message.log_time)
            for _, channel, message in reader.iter_messages(topics=["/clock", "/after_clock"], log_time_order=False)
        ]
    assert file_order == [("/after_clock", period_ns), ("/clock", period_ns), ("/after_clock", period_ns)]


def parameters_so_far(path: Path) -> dict[str, dict[str, Any]]:
    """The parameter records in the file as it is now (empty while a read races the tail rewrite)."""
    try:
        return recorded_parameters(path)
    except (OSError, McapError, ValueError, struct.error):
        return {}


def test_records_the_parameters_of_every_node_it_discovers(tmp_path: Path, domain_id: int) -> None:
    """A node started after the recorder is asked for all its parameters; one without services is named."""
    output = tmp_path / "parameters.mcap"
    log = tmp_path / "recorder.log"
    with running_recorder(domain_id, output, log, "discovery_period:=0.05", "parameter_timeout:=1.0") as recorder:
        with publisher_node(domain_id) as node:
            node.declare_parameter("gain", 0.25)
            node.declare_parameter("limits.torque", [1.5, 2.0])
            node.declare_parameter("tool", "pen")
            silent = Node("silent_driver", context=node.context, start_parameter_services=False)
            executor = SingleThreadedExecutor(context=node.context)
            executor.add_node(node)

            def answered() -> bool:
                executor.spin_once(timeout_sec=0.05)
                return "/recorder_test_publisher" in parameters_so_far(output)

            poll_until(answered, "the recorder to record the test node's parameters", MATCH_TIMEOUT)
            poll_until(
                lambda: "no parameters recorded for /silent_driver" in log.read_text(), "the warning", MATCH_TIMEOUT
            )
            silent.destroy_node()
        recorder.send_signal(signal.SIGINT)
        assert recorder.wait(timeout=15) == 0
    parameters = recorded_parameters(output)
    assert set(parameters) == {"/recorder", "/recorder_test_publisher"}
    mine = parameters["/recorder_test_publisher"]
    assert (mine["gain"], mine["limits.torque"], mine["tool"]) == (0.25, [1.5, 2.0], "pen")
    assert parameters["/recorder"]["output"] == str(output)
    assert parameters["/recorder"]["parameter_timeout"] == 1.0
    params_file = tmp_path / "node.yaml"
    params_file.write_text(parameter_file_text("/recorder_test_publisher", mine))
    assert read_parameter_file(params_file) == {"/recorder_test_publisher": mine}


@pytest.mark.parametrize(
    ("output_name", "existing", "complaint"),
    [
        ("missing_folder/run.mcap", False, "does not exist"),
        (None, False, "required"),
        ("taken.mcap", True, "overwrite:=true"),
    ],
    ids=["missing-folder", "no-output", "existing-file"],
)
def test_bad_output_exits_with_clear_error(
    tmp_path: Path, domain_id: int, output_name: str | None, existing: bool, complaint: str
) -> None:
    """A missing folder, no output at all, or an existing file: non-zero exit and a message naming ``output``."""
    output = None if output_name is None else tmp_path / output_name
    if existing:
        output.write_bytes(b"keep")
    result = subprocess.run(
        recorder_command(output), env=recorder_env(domain_id), capture_output=True, text=True, timeout=30
    )
    assert result.returncode != 0
    assert "output" in result.stderr and complaint in result.stderr, result.stderr
    assert "Traceback" not in result.stderr
    if existing:
        assert output.read_bytes() == b"keep"


def test_offered_qos_yaml_round_trips_through_rosbags() -> None:
    """The YAML uses rosbag2's keys and policy names; rosbags parses it back to the same profile."""
    profile = QoSProfile(depth=7, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    text = offered_qos_profiles_yaml([profile])
    assert text.startswith("- history: keep_last\n  depth: 7\n  reliability: reliable\n  durability: transient_local\n")
    (parsed,) = parse_qos(text)
    assert (parsed.history.name, parsed.depth, parsed.reliability.name, parsed.durability.name) == (
        "KEEP_LAST",
        7,
        "RELIABLE",
        "TRANSIENT_LOCAL",
    )
    assert (parsed.deadline.sec, parsed.deadline.nsec) == (0, 0)
    assert offered_qos_profiles_yaml([]) == ""
