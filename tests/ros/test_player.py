"""The bag player as a process: real bags (our recorder's, rosbags', cut ones) played into real subscribers.

Every test runs on its own random ROS domain limited to this machine; the test process
subscribes (or answers, or records) with rclpy in the same domain.
"""

from __future__ import annotations

import math
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2.metadata import parse_qos
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from adaptive_force_control_ros.bags.bag_reading import BagError, BagMessage, open_bag
from adaptive_force_control_ros.bags.mcap_checkpoint_writer import CheckpointingMcapWriter
from adaptive_force_control_ros.bags.message_definitions import full_message_definition
from adaptive_force_control_ros.bags.recorded_qos import (
    DEFAULT_OFFER,
    INFINITE_NS,
    PLAYBACK_DEPTH,
    QosError,
    parse_offered_qos_profiles,
    playback_qos,
)
from adaptive_force_control_ros.bags.recorder_node import offered_qos_profiles_yaml
from adaptive_force_control_ros.replay.playback_timing import ClockTick, PlaybackClock, with_clock_ticks
from adaptive_force_control_ros.replay.publishers import ACKNOWLEDGE_TIMEOUT
from support.polling import poll_until
from support.ros_probe import ProbeNode
from support.ros_processes import ROOT, isolated_env, start_module, stop

PLAYER = "adaptive_force_control_ros.replay.player_node"
RECORDER = "adaptive_force_control_ros.bags.recorder_node"
RELIABLE = QoSProfile(depth=1000)
LATCHED = QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
BEST_EFFORT = QoSProfile(depth=100, reliability=QoSReliabilityPolicy.BEST_EFFORT)
T0 = 5_000_000_000  # log time of the synthetic bags' first message
MS = 1_000_000


@pytest.fixture(autouse=True)
def localhost_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """The test process's own nodes discover on this machine only, like the children."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def type_name(msg_type: type) -> str:
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def write_bag(path: Path, topics: dict[str, tuple[type, QoSProfile]], messages: list[tuple[str, int, Any]]) -> None:
    """An MCAP file as our recorder writes it; a message given as bytes is stored as it is."""
    with CheckpointingMcapWriter(path, chunk_bytes=4096) as writer:
        schemas: dict[type, int] = {}
        channels = {}
        for topic, (msg_type, qos) in topics.items():
            if msg_type not in schemas:
                definition = full_message_definition(type_name(msg_type)).encode()
                schemas[msg_type] = writer.register_schema(type_name(msg_type), "ros2msg", definition)
            metadata = {"offered_qos_profiles": offered_qos_profiles_yaml([qos])}
            channels[topic] = writer.register_channel(topic, "cdr", schemas[msg_type], metadata)
        for topic, log_time, message in messages:
            data = message if isinstance(message, bytes) else serialize_message(message)
            writer.add_message(channels[topic], log_time, data)


def string_bag(path: Path, topics: tuple[str, ...], seconds: float, hz: float = 100.0) -> list[tuple[str, int, Any]]:
    """A bag of String topics at ``hz`` for ``seconds`` (the ends included); its messages."""
    count = round(seconds * hz) + 1
    messages = [
        (topic, T0 + round(index * 1e9 / hz), String(data=f"{topic} {index}"))
        for index in range(count)
        for topic in topics
    ]
    write_bag(path, {topic: (String, RELIABLE) for topic in topics}, messages)
    return messages


def on_the_wire(data: bytes) -> bytes:
    """A payload as a subscriber receives it: the middleware pads the CDR to a multiple of 4 bytes
    (so a recorder's bytes replay identically, serialize_message()'s may not)."""
    return data + bytes(-len(data) % 4)


def bag_messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """(log time, payload) per topic, in log-time order, read with the mcap library."""
    messages: dict[str, list[tuple[int, bytes]]] = {}
    with path.open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            messages.setdefault(channel.topic, []).append((message.log_time, message.data))
    return messages


def offered_qos(path: Path) -> dict[str, Any]:
    """The first offered profile per topic, parsed by rosbags."""
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    return {
        channel.topic: parse_qos(channel.metadata["offered_qos_profiles"])[0] for channel in summary.channels.values()
    }


class Listener(ProbeNode):
    """Raw subscriptions in the test process: payloads and arrival times per topic; the player's services."""

    def __init__(self, domain: int, topics: dict[str, type], qos: dict[str, QoSProfile]):
        super().__init__("player_test_listener", domain)
        self.received: dict[str, list[bytes]] = {topic: [] for topic in topics}
        self.arrivals: dict[str, list[float]] = {topic: [] for topic in topics}
        for topic, msg_type in topics.items():
            profile = qos.get(topic, RELIABLE)
            self.node.create_subscription(msg_type, topic, partial(self._on_message, topic), profile, raw=True)
        self.start()

    def _on_message(self, topic: str, data: bytes) -> None:
        self.received[topic].append(data)
        self.arrivals[topic].append(time.monotonic())

    def call(self, service_type: type, name: str, request: Any) -> Any:
        client = self.node.create_client(service_type, name)
        self.spin_until(client.service_is_ready, f"service {name}", timeout=15.0)
        future = client.call_async(request)
        self.spin_until(future.done, f"the answer of {name}", timeout=15.0)
        self.node.destroy_client(client)
        return future.result()


@contextmanager
def listening(
    env: dict[str, str], topics: dict[str, type], qos: dict[str, QoSProfile] | None = None
) -> Iterator[Listener]:
    """A Listener on the domain of ``env`` (reliable, volatile unless ``qos`` says otherwise for a topic)."""
    listener = Listener(int(env["ROS_DOMAIN_ID"]), topics, qos or {})
    try:
        yield listener
    finally:
        listener.close()


@contextmanager
def running(module: str, args: list[str], env: dict[str, str], log: Path) -> Iterator[subprocess.Popen]:
    """A child process, stopped (SIGINT, then SIGKILL) on the way out if it still runs."""
    process = start_module(module, args, env, log)
    try:
        yield process
    finally:
        stop(process)


def wait_for_exit(listener: Listener, process: subprocess.Popen, timeout: float = 60.0) -> int:
    """Spin the listener until ``process`` ends, then a little longer for messages in flight; its exit code."""
    listener.spin_until(lambda: process.poll() is not None, "the player to finish", timeout)
    settle = time.monotonic() + 0.3
    listener.spin_until(lambda: time.monotonic() > settle, "messages in flight")
    return process.returncode


def summary_line(log: Path) -> str:
    lines = [line for line in log.read_text().splitlines() if "] [player]: played " in line]
    assert lines, f"no summary in {log}:\n{log.read_text()}"
    return lines[-1]


# the ROS-free parts -----------------------------------------------------------------------


def test_offered_qos_profiles_are_read_in_every_form_and_adapted_as_rosbag2_plays() -> None:
    """Our recorder's YAML text, rosbags' version-9 list and version-8 text (enum numbers) read alike;
    agreeing publishers are replayed with their profile, disagreeing ones with the default offer."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2.metadata import dump_qos_v8, dump_qos_v9

    infinite = QosTime(9223372036, 854775807)
    latched = Qos(
        QosHistory.KEEP_LAST, 5, QosReliability.BEST_EFFORT, QosDurability.TRANSIENT_LOCAL,
        infinite, QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0x7FFFFFFF, 0xFFFFFFFF), False,
    )  # fmt: skip
    forms = [dump_qos_v8([latched]), dump_qos_v9([latched]), yaml.safe_dump(dump_qos_v9([latched]))]
    parsed = [parse_offered_qos_profiles(form, "test") for form in forms]
    assert parsed[0] == parsed[1] == parsed[2]
    (profile,) = parsed[0]
    assert (profile.reliability, profile.durability, profile.depth) == ("best_effort", "transient_local", 5)
    assert profile.deadline_ns == profile.liveliness_lease_duration_ns == INFINITE_NS  # Foxy's infinity too
    assert parse_offered_qos_profiles("", "test") == parse_offered_qos_profiles("[]", "test") == []
    recorded = parse_offered_qos_profiles(offered_qos_profiles_yaml([LATCHED, LATCHED]), "test")
    offer, mixed = playback_qos(recorded)
    assert not mixed
    assert (offer.reliability, offer.durability, offer.history) == ("reliable", "transient_local", "keep_last")
    assert playback_qos([replace(offer, depth=0)])[0].depth == PLAYBACK_DEPTH  # depth unknown (Fast DDS)
    offer, mixed = playback_qos([*recorded, profile])
    assert mixed and (offer.reliability, offer.durability) == ("reliable", "volatile")
    assert playback_qos([])[0] == replace(DEFAULT_OFFER, depth=PLAYBACK_DEPTH)
    with pytest.raises(QosError, match="test, profile 1: reliability must be one of"):
        parse_offered_qos_profiles([{"reliability": "sometimes"}], "test")


def test_playback_clock_paces_pauses_and_ticks() -> None:
    clock = PlaybackClock(rate=2.0)
    assert clock.due(T0) == math.inf  # not started
    clock.start(T0, now=100.0)
    assert clock.due(T0 + 1_000_000_000) == pytest.approx(100.5)
    assert clock.pause(100.2) and not clock.pause(100.3) and clock.due(T0) == math.inf
    assert clock.resume(101.2) and not clock.resume(101.3)
    assert clock.due(T0 + 1_000_000_000) == pytest.approx(101.5) and clock.paused_seconds == pytest.approx(1.0)
    assert PlaybackClock(rate=math.inf).due(0) == math.inf
    fast = PlaybackClock(rate=math.inf)
    fast.start(T0, 0.0)
    assert fast.due(T0 + 10**12) == -math.inf
    messages = [BagMessage("/a", time_ns, time_ns, b"") for time_ns in (0, 0, 5 * MS, 40 * MS)]
    events = list(with_clock_ticks(messages, 10 * MS))
    ticks = [event.time_ns for event in events if isinstance(event, ClockTick)]
    assert ticks == [0, 5 * MS, 15 * MS, 25 * MS, 35 * MS, 40 * MS]
    assert [event for event in events if isinstance(event, BagMessage)] == messages
    assert isinstance(events[events.index(messages[3]) - 1], ClockTick)


def test_a_rosbag2_directory_of_several_files_is_merged_in_log_time_order(tmp_path: Path) -> None:
    """Two split files listed in metadata.yaml (QoS there as rosbags writes it), an unlisted one left out."""
    bag = tmp_path / "split"
    bag.mkdir()
    messages = [("/a", T0 + index * MS, String(data=str(index))) for index in range(10)]
    write_bag(bag / "split_0.mcap", {"/a": (String, RELIABLE)}, messages[0::2])
    write_bag(bag / "split_1.mcap", {"/a": (String, RELIABLE)}, messages[1::2])
    write_bag(bag / "stray.mcap", {"/a": (String, RELIABLE)}, messages[:1])
    latched = yaml.safe_load(offered_qos_profiles_yaml([LATCHED]))
    metadata = {
        "rosbag2_bagfile_information": {
            "version": 9,
            "storage_identifier": "mcap",
            "relative_file_paths": ["split_0.mcap", "split_1.mcap"],
            "topics_with_message_count": [
                {"message_count": 10, "topic_metadata": {"name": "/a", "type": "std_msgs/msg/String",
                                                         "offered_qos_profiles": latched}},
            ],
        }
    }  # fmt: skip
    (bag / "metadata.yaml").write_text(yaml.safe_dump(metadata))
    warnings: list[str] = []
    opened = open_bag(bag, on_warning=warnings.append)
    assert [message.data for message in opened.messages()] == [serialize_message(msg) for _, _, msg in messages]
    assert opened.topics["/a"].message_count == 10
    assert opened.topics["/a"].offered_qos[0].durability == "transient_local"
    assert warnings == [f"{bag}: not playing stray.mcap: metadata.yaml does not list them"]
    first, last = opened.window(0.002, 0.004)
    window = [message.log_time_ns - T0 for message in opened.messages(["/a"], first, last)]
    assert window == [index * MS for index in range(2, 7)]
    assert opened.count_messages(["/a"], first, last) == 5
    with pytest.raises(BagError, match="has no topic /b"):
        list(opened.messages(["/b"]))


# record -> play -> record -----------------------------------------------------------------


def publish_test_topics(domain: int) -> dict[str, int]:
    """Publish several types and QoS while a recorder records them; the counts published."""
    probe = ProbeNode("player_test_publisher", domain)
    try:
        publishers = {
            "/joint_states": probe.node.create_publisher(JointState, "/joint_states", RELIABLE),
            "/ft_sensor/wrench": probe.node.create_publisher(WrenchStamped, "/ft_sensor/wrench", RELIABLE),
            "/reference": probe.node.create_publisher(JointTrajectory, "/reference", RELIABLE),
            "/status": probe.node.create_publisher(String, "/status", LATCHED),
            "/chatter": probe.node.create_publisher(String, "/chatter", BEST_EFFORT),
        }
        probe.start()
        for topic, publisher in publishers.items():
            probe.spin_until(lambda p=publisher: p.get_subscription_count() >= 1, f"the recorder on {topic}")
        counts = dict.fromkeys(publishers, 0)
        for index in range(60):
            ns = T0 + index * 5 * MS
            state = JointState(name=["joint1", "joint2"], position=[0.1 * index, -0.2 * index], velocity=[1.0, 2.0])
            state.header.stamp = stamp(ns)
            wrench = WrenchStamped()
            wrench.header.stamp, wrench.header.frame_id = stamp(ns), "tool0"
            wrench.wrench.force.x = float(index)
            publishers["/joint_states"].publish(state)
            publishers["/ft_sensor/wrench"].publish(wrench)
            counts["/joint_states"] += 1
            counts["/ft_sensor/wrench"] += 1
            if index % 10 == 0:
                reference = JointTrajectory(joint_names=["r_f", "r_p"])
                reference.header.stamp = stamp(ns)
                reference.points = [
                    JointTrajectoryPoint(positions=[0.0, 0.01 * k], effort=[-15.0, 0.0]) for k in range(200)
                ]
                publishers["/reference"].publish(reference)
                publishers["/status"].publish(String(data=f"status {index}"))
                counts["/reference"] += 1
                counts["/status"] += 1
            if index % 3 == 0:
                publishers["/chatter"].publish(String(data=f"chatter {index}"))
                counts["/chatter"] += 1
            deadline = time.monotonic() + 0.005
            probe.spin_until(lambda d=deadline: time.monotonic() > d, "the next sample")
        return counts
    finally:
        probe.close()


def recorded_counts(path: Path) -> dict[str, int]:
    try:
        with path.open("rb") as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # the recorder is rewriting the tail
        return {}
    counts = summary.statistics.channel_message_counts
    return {channel.topic: counts.get(channel.id, 0) for channel in summary.channels.values()}


def wait_for_counts(path: Path, wanted: dict[str, int], timeout: float = 20.0) -> None:
    poll_until(
        lambda: all(recorded_counts(path).get(topic, 0) >= count for topic, count in wanted.items()),
        f"{path} to hold {wanted}",
        timeout,
    )


def decoded(path: Path, topic: str) -> list[Any]:
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [message for _, _, _, message in reader.iter_decoded_messages(topics=[topic])]


def test_record_play_record_gives_the_same_messages_and_qos(tmp_path: Path) -> None:
    """Our recorder's bag, played at rate 5 into a second recorder: same payload bytes, order, stamps and QoS."""
    env = isolated_env()
    first, second = tmp_path / "first.mcap", tmp_path / "second.mcap"
    reliable_topics = ["/joint_states", "/ft_sensor/wrench", "/reference", "/status"]
    with running(RECORDER, ["--ros-args", "-p", f"output:={first}"], env, tmp_path / "first.log") as recorder:
        counts = publish_test_topics(int(env["ROS_DOMAIN_ID"]))
        wait_for_counts(first, {topic: counts[topic] for topic in reliable_topics})
        assert stop(recorder) == [0]
    recorded = bag_messages(first)
    topics = [*reliable_topics, "/chatter"]
    with running(RECORDER, ["--ros-args", "-p", f"output:={second}"], env, tmp_path / "second.log") as recorder:
        player = start_module(
            PLAYER,
            [str(first), "--rate", "5", "--wait-for-subscribers", "1", "--topics", *topics],
            env,
            tmp_path / "player.log",
        )
        assert player.wait(timeout=60) == 0, (tmp_path / "player.log").read_text()
        wait_for_counts(second, {topic: len(recorded[topic]) for topic in reliable_topics})
        assert stop(recorder) == [0]
    replayed = bag_messages(second)
    for topic in reliable_topics:
        assert [data for _, data in replayed[topic]] == [data for _, data in recorded[topic]], topic
    # best effort both ways: what arrives is the recorded messages, in order, byte for byte
    chatter = [data for _, data in replayed.get("/chatter", [])]
    recorded_chatter = [data for _, data in recorded["/chatter"]]
    assert len(chatter) >= len(recorded_chatter) // 2
    iterator = iter(recorded_chatter)
    assert all(any(data == candidate for candidate in iterator) for data in chatter)
    for topic in ("/joint_states", "/ft_sensor/wrench", "/reference"):
        stamps = [
            [(m.header.stamp.sec, m.header.stamp.nanosec) for m in decoded(path, topic)] for path in (first, second)
        ]
        assert stamps[1] == stamps[0], topic
    qos_first, qos_second = offered_qos(first), offered_qos(second)
    for topic in topics:
        assert (qos_second[topic].reliability, qos_second[topic].durability) == (
            qos_first[topic].reliability,
            qos_first[topic].durability,
        ), topic
    assert qos_second["/status"].durability.name == "TRANSIENT_LOCAL"
    assert qos_second["/chatter"].reliability.name == "BEST_EFFORT"
    clock = [m.clock.sec * 1_000_000_000 + m.clock.nanosec for m in decoded(second, "/clock")]
    log_times = [time_ns for topic in topics for time_ns, _ in recorded[topic]]
    assert clock and min(log_times) <= clock[0] and clock[-1] <= max(log_times)
    assert clock == sorted(clock)
    assert len(set(clock)) >= len({time_ns for topic in reliable_topics for time_ns, _ in recorded[topic]})


# other writers, cut files ------------------------------------------------------------------


def test_a_bag_written_by_rosbags_plays(tmp_path: Path) -> None:
    """A rosbag2 directory from rosbags' Writer (metadata version 9, MCAP storage): what arrives decodes to
    what was written, and the QoS written into metadata.yaml is offered."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    latched = Qos(
        QosHistory.KEEP_LAST,
        1,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL,
        QosTime(0, 0),
        QosTime(0, 0),
        QosLiveliness.AUTOMATIC,
        QosTime(0, 0),
        False,
    )
    bag = tmp_path / "rosbags_bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        joints = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        wrench = writer.add_connection("/ft_sensor/wrench", "geometry_msgs/msg/WrenchStamped", typestore=store)
        status = writer.add_connection(
            "/status", "std_msgs/msg/String", typestore=store, offered_qos_profiles=[latched]
        )
        header = types["std_msgs/msg/Header"]
        for index in range(20):
            ns = T0 + index * MS
            head = header(stamp=types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id="")
            state = types["sensor_msgs/msg/JointState"](
                header=head,
                name=["joint1"],
                position=np.array([0.5 * index]),
                velocity=np.array([]),
                effort=np.array([]),
            )
            vector = types["geometry_msgs/msg/Vector3"]
            reading = types["geometry_msgs/msg/WrenchStamped"](
                header=head,
                wrench=types["geometry_msgs/msg/Wrench"](
                    force=vector(x=float(index), y=0.0, z=0.0), torque=vector(x=0.0, y=0.0, z=0.0)
                ),
            )
            writer.write(joints, ns, store.serialize_cdr(state, "sensor_msgs/msg/JointState"))
            writer.write(wrench, ns, store.serialize_cdr(reading, "geometry_msgs/msg/WrenchStamped"))
        writer.write(
            status, T0 + 19 * MS, store.serialize_cdr(types["std_msgs/msg/String"](data="ready"), "std_msgs/msg/String")
        )
    env = isolated_env()
    log = tmp_path / "player.log"
    topics = {"/joint_states": JointState, "/ft_sensor/wrench": WrenchStamped, "/status": String}
    with listening(env, topics, {"/status": LATCHED}) as listener:
        player = start_module(PLAYER, [str(bag), "--rate", "0", "--wait-for-subscribers", "1", "--no-clock"], env, log)
        assert wait_for_exit(listener, player) == 0, log.read_text()
        received = listener.received
    states = [deserialize_message(data, JointState) for data in received["/joint_states"]]
    assert [list(state.position) for state in states] == [[0.5 * index] for index in range(20)]
    assert [state.header.stamp.nanosec for state in states] == [(T0 + index * MS) % 10**9 for index in range(20)]
    assert [deserialize_message(d, WrenchStamped).wrench.force.x for d in received["/ft_sensor/wrench"]] == [
        float(index) for index in range(20)
    ]
    assert [deserialize_message(d, String).data for d in received["/status"]] == ["ready"]
    assert "publishing /status [std_msgs/msg/String] (reliable, transient_local, keep_last 1)" in log.read_text()


def test_a_killed_recording_and_a_file_cut_at_any_byte_play(tmp_path: Path) -> None:
    """SIGKILL of our recorder: every message of the file is played. The same file cut inside a chunk:
    the messages before the cut are played and the log says where the file ends. A corrupt chunk is
    skipped with a warning, the rest played."""
    env = isolated_env()
    killed = tmp_path / "killed.mcap"
    recorder = start_module(
        RECORDER, ["--ros-args", "-p", f"output:={killed}", "-p", "chunk_seconds:=0.2"], env, tmp_path / "rec.log"
    )
    try:
        probe = ProbeNode("player_test_publisher", int(env["ROS_DOMAIN_ID"]))
        publisher = probe.node.create_publisher(String, "/steady", RELIABLE)
        probe.start()
        probe.spin_until(lambda: publisher.get_subscription_count() >= 1, "the recorder")
        start = time.monotonic()
        for index in range(240):
            publisher.publish(String(data=f"steady {index}"))
            probe.spin_until(lambda i=index: time.monotonic() > start + (i + 1) / 200, "the next message")
        probe.close()
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
    finally:
        stop(recorder)
    kept = [data for _, data in bag_messages(killed)["/steady"]]
    assert 0 < len(kept) < 240

    def play(path: Path, name: str) -> tuple[list[bytes], str]:
        log = tmp_path / f"{name}.log"
        with listening(env, {"/steady": String}) as listener:
            args = [str(path), "--rate", "0", "--wait-for-subscribers", "1", "--no-clock", "--topics", "/steady"]
            assert wait_for_exit(listener, start_module(PLAYER, args, env, log)) == 0, log.read_text()
            return listener.received["/steady"], log.read_text()

    received, _ = play(killed, "killed")
    assert received == kept

    with killed.open("rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    torn = chunks[len(chunks) // 2]
    cut_at = torn.chunk_start_offset + torn.chunk_length // 2
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(killed.read_bytes()[:cut_at])
    received, log = play(cut, "cut")
    before_tear = sum(1 for time_ns, _ in bag_messages(killed)["/steady"] if time_ns < torn.message_start_time)
    assert before_tear <= len(received) < len(kept)
    assert received == kept[: len(received)]
    assert f"ends at byte {cut_at} inside a record that starts at byte {torn.chunk_start_offset}" in log
    assert "the recording was cut there" in log

    damaged = bytearray(killed.read_bytes())
    damaged[torn.chunk_start_offset + torn.chunk_length - 20] ^= 0xFF  # inside the chunk's compressed records
    corrupt = tmp_path / "corrupt.mcap"
    corrupt.write_bytes(bytes(damaged))
    received, log = play(corrupt, "corrupt")
    assert f"skipping the chunk at byte {torn.chunk_start_offset}" in log
    lost = [
        data
        for time_ns, data in bag_messages(killed)["/steady"]
        if torn.message_start_time <= time_ns <= torn.message_end_time
    ]
    assert received == [data for data in kept if data not in lost]


# options ----------------------------------------------------------------------------------


def test_start_offset_duration_topics_and_remap_select_exactly(tmp_path: Path) -> None:
    """0.5 s from 0.5 s into a 2 s bag, one topic renamed: exactly its messages in [0.5, 1.0] s, a corrupt
    payload among them passed on byte for byte; /clock from 0.5 s to 1.0 s; nothing else."""
    bag = tmp_path / "bag.mcap"
    messages = string_bag(bag, ("/a", "/b"), seconds=2.0)
    corrupt = b"\x00\x01\x00\x00\xff\xff\xff\x7fnot a string"
    messages = [(topic, ns, corrupt if (topic, ns) == ("/a", T0 + 700 * MS) else msg) for topic, ns, msg in messages]
    write_bag(bag, {"/a": (String, RELIABLE), "/b": (String, RELIABLE)}, messages)
    env = isolated_env()
    log = tmp_path / "player.log"
    with listening(env, {"/renamed": String, "/a": String, "/b": String, "/clock": Clock}) as listener:
        args = [str(bag), "--start-offset", "0.5", "--playback-duration", "0.5", "--topics", "/a"]
        args += ["--remap", "/a:=/renamed", "--rate", "0", "--wait-for-subscribers", "1"]
        assert wait_for_exit(listener, start_module(PLAYER, args, env, log)) == 0, log.read_text()
        received = listener.received
    expected = [
        on_the_wire(msg if isinstance(msg, bytes) else serialize_message(msg))
        for topic, ns, msg in messages
        if topic == "/a" and T0 + 500 * MS <= ns <= T0 + 1000 * MS
    ]
    assert len(expected) == 51
    assert received["/renamed"] == expected
    assert received["/a"] == received["/b"] == []
    clock = [deserialize_message(data, Clock).clock for data in received["/clock"]]
    clock_ns = [c.sec * 1_000_000_000 + c.nanosec for c in clock]
    assert clock_ns[0] == T0 + 500 * MS and clock_ns[-1] == T0 + 1000 * MS and clock_ns == sorted(clock_ns)
    assert "publishing /a as /renamed" in log.read_text()


def test_the_player_waits_for_acknowledgements_and_names_the_topics_never_acknowledged(tmp_path: Path) -> None:
    """A reliable subscriber that stops (its process SIGSTOPped) acknowledges nothing: the player waits
    ACKNOWLEDGE_TIMEOUT for it before exiting, then names the topic in a warning; a running one is waited for
    until it has everything (the 10x record-play-record test of test_bag_rerun)."""
    bag = tmp_path / "bag.mcap"
    string_bag(bag, ("/a",), seconds=1.0)
    env = isolated_env()
    recorder_log = tmp_path / "recorder.log"
    output = tmp_path / "stopped.mcap"
    with running(RECORDER, ["--ros-args", "-p", f"output:={output}"], env, recorder_log) as recorder:
        log = tmp_path / "player.log"
        args = [str(bag), "--rate", "0", "--wait-for-subscribers", "1", "--no-clock", "--start-paused"]
        player = start_module(PLAYER, args, env, log)
        poll_until(lambda: "paused: call ~/resume" in log.read_text(), "the player to see the recorder", 30.0)
        recorder.send_signal(signal.SIGSTOP)
        try:
            with listening(env, {}) as listener:
                assert listener.call(Trigger, "/player/resume", Trigger.Request()).success
            assert player.wait(timeout=60) == 0, log.read_text()
        finally:
            recorder.send_signal(signal.SIGCONT)
    text = log.read_text()
    assert f"/a: not all acknowledged by their subscribers within {ACKNOWLEDGE_TIMEOUT:g} s" in text, text
    assert "] [player]: played 101 messages" in text


@pytest.mark.realtime
def test_rate_one_takes_the_bag_duration(tmp_path: Path) -> None:
    """A 2 s bag at --rate 1 takes about 2 s of wall time (loose bounds: this VM stalls)."""
    bag = tmp_path / "bag.mcap"
    string_bag(bag, ("/a",), seconds=2.0)
    env = isolated_env()
    log = tmp_path / "player.log"
    with listening(env, {"/a": String}) as listener:
        args = [str(bag), "--rate", "1", "--wait-for-subscribers", "1", "--no-clock"]
        assert wait_for_exit(listener, start_module(PLAYER, args, env, log)) == 0, log.read_text()
        arrivals = listener.arrivals["/a"]
    assert len(arrivals) == 201
    took = arrivals[-1] - arrivals[0]
    summary = summary_line(log)
    print(f"2 s bag at rate 1: {took:.3f} s between first and last arrival; {summary.split(']: ')[-1]}")
    assert 1.5 < took < 4.0
    assert re.search(r"lateness behind schedule: median [0-9.]+ ms", summary)


@pytest.mark.realtime
def test_pause_and_resume_through_the_services(tmp_path: Path) -> None:
    """~/pause stops the playback (nothing arrives), ~/resume continues where it stopped (no catching
    up); ~/toggle_paused and ~/set_paused do the same; everything arrives in order."""
    bag = tmp_path / "bag.mcap"
    messages = string_bag(bag, ("/a",), seconds=1.5)
    env = isolated_env()
    log = tmp_path / "player.log"
    with listening(env, {"/a": String}) as listener:
        args = [str(bag), "--rate", "1", "--wait-for-subscribers", "1", "--no-clock"]
        player = start_module(PLAYER, args, env, log)
        try:
            listener.spin_until(lambda: len(listener.received["/a"]) >= 20, "the first messages")
            assert listener.call(Trigger, "/player/pause", Trigger.Request()).success
            assert not listener.call(Trigger, "/player/pause", Trigger.Request()).success
            settle = time.monotonic() + 0.2
            listener.spin_until(lambda: time.monotonic() > settle, "messages in flight")
            count = len(listener.received["/a"])
            quiet = time.monotonic() + 1.0
            listener.spin_until(lambda: time.monotonic() > quiet, "a second of pause")
            assert len(listener.received["/a"]) == count, "messages arrived while paused"
            resumed = listener.call(Trigger, "/player/resume", Trigger.Request())
            assert resumed.success and resumed.message.startswith("resumed at bag time")
            resumed_at = time.monotonic()
            listener.spin_until(lambda: len(listener.received["/a"]) >= count + 30, "messages after resuming")
            assert listener.call(Trigger, "/player/toggle_paused", Trigger.Request()).message.startswith("paused")
            assert not listener.call(SetBool, "/player/set_paused", SetBool.Request(data=True)).success
            assert listener.call(SetBool, "/player/set_paused", SetBool.Request(data=False)).success
            assert wait_for_exit(listener, player) == 0, log.read_text()
        finally:
            stop(player)
        received, arrivals = listener.received["/a"], listener.arrivals["/a"]
    assert received == [on_the_wire(serialize_message(msg)) for _, _, msg in messages]
    remaining = (len(received) - count) / 100.0
    assert arrivals[-1] - resumed_at > 0.7 * remaining, "the playback caught up after the pause"
    assert re.search(r"\([1-9][0-9.]* s paused\)", summary_line(log))


def test_loop_plays_again_until_sigint(tmp_path: Path) -> None:
    bag = tmp_path / "bag.mcap"
    messages = string_bag(bag, ("/a",), seconds=0.3)
    env = isolated_env()
    log = tmp_path / "player.log"
    with listening(env, {"/a": String}) as listener:
        args = [str(bag), "--loop", "--wait-for-subscribers", "1", "--no-clock"]
        player = start_module(PLAYER, args, env, log)
        try:
            listener.spin_until(lambda: len(listener.received["/a"]) >= 2 * len(messages) + 5, "two passes")
            player.send_signal(signal.SIGINT)
            assert player.wait(timeout=15) == 0
        finally:
            stop(player)
        received = listener.received["/a"]
    once = [on_the_wire(serialize_message(msg)) for _, _, msg in messages]
    assert received[: 2 * len(once)] == once + once
    assert "looping: pass 2" in log.read_text()
    assert "played" in summary_line(log)


class AnsweringController(ProbeNode):
    """Answers each joint state on /effort_controller/commands, except the one with position ``skip``;
    notes, per state, how many answers and wrenches came before it."""

    def __init__(self, domain: int, skip: float):
        super().__init__("player_test_controller", domain)
        self.skip = skip
        self.states: list[tuple[float, int, int]] = []
        self.wrenches = 0
        self.answers = 0
        self.command = self.node.create_publisher(Float64MultiArray, "/effort_controller/commands", RELIABLE)
        self.node.create_subscription(JointState, "/joint_states", self.on_state, RELIABLE)
        self.node.create_subscription(WrenchStamped, "/ft_sensor/wrench", self.on_wrench, RELIABLE)
        self.start()

    def on_wrench(self, _: WrenchStamped) -> None:
        self.wrenches += 1

    def on_state(self, msg: JointState) -> None:
        self.states.append((msg.position[0], self.answers, self.wrenches))
        if msg.position[0] != self.skip:
            self.command.publish(Float64MultiArray(data=[msg.position[0]]))
            self.answers += 1


def test_lockstep_waits_for_each_answer(tmp_path: Path) -> None:
    """--answer-topic: each joint state goes out only after the previous one was answered (or timed out),
    with its wrench before it; the one unanswered state is counted; the recorded commands are not played."""
    bag = tmp_path / "bag.mcap"
    messages = []
    for index in range(100):
        ns = T0 + index * 5 * MS
        state = JointState(name=["joint1"], position=[float(index)])
        state.header.stamp = stamp(ns)
        wrench = WrenchStamped()
        wrench.header.stamp = stamp(ns)
        messages += [("/joint_states", ns, state), ("/ft_sensor/wrench", ns, wrench)]
        messages.append(("/effort_controller/commands", ns + MS, Float64MultiArray(data=[-1.0])))
    topics = {
        "/joint_states": (JointState, RELIABLE),
        "/ft_sensor/wrench": (WrenchStamped, RELIABLE),
        "/effort_controller/commands": (Float64MultiArray, RELIABLE),
    }
    write_bag(bag, topics, messages)
    env = isolated_env()
    log = tmp_path / "player.log"
    controller = AnsweringController(int(env["ROS_DOMAIN_ID"]), skip=40.0)
    try:
        args = [str(bag), "--answer-topic", "/effort_controller/commands", "--answer-timeout", "0.3"]
        args += ["--wait-for-subscribers", "1", "--no-clock"]
        player = start_module(PLAYER, args, env, log)
        try:
            controller.spin_until(lambda: player.poll() is not None, "the player to finish", timeout=60)
        finally:
            stop(player)
        assert player.returncode == 0, log.read_text()
        states = controller.states
    finally:
        controller.close()
    assert [position for position, _, _ in states] == [float(index) for index in range(100)]
    assert [answers for _, answers, _ in states] == [index - (index > 40) for index in range(100)]
    assert all(wrenches >= index for index, (_, _, wrenches) in enumerate(states))
    text = log.read_text()
    assert "lockstep: 100 triggers, 99 answered, 1 unanswered" in summary_line(log)
    assert "not playing the recorded /effort_controller/commands: it is the answer topic" in text
    assert "no answer on /effort_controller/commands to the /joint_states message at bag time 0.200 s" in text


# bad inputs ---------------------------------------------------------------------------------


def run_player(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", PLAYER, *args], env=isolated_env(), capture_output=True, text=True, timeout=60, cwd=ROOT
    )


def test_bad_inputs_exit_2_with_a_clear_message(tmp_path: Path) -> None:
    bag = tmp_path / "bag.mcap"
    string_bag(bag, ("/a",), seconds=0.1)
    text_file = tmp_path / "notes.txt"
    text_file.write_text("not a bag\n")
    empty = tmp_path / "empty.mcap"
    write_bag(empty, {"/a": (String, RELIABLE)}, [])
    cases = {
        "missing file": ([str(tmp_path / "nope.mcap")], "nope.mcap: no such file or directory"),
        "not MCAP": ([str(text_file)], "is not an MCAP file"),
        "no messages": ([str(empty)], "holds no messages"),
        "unknown topic": ([str(bag), "--topics", "/nope"], "--topics: " + f"{bag} has no topic /nope (it has /a)"),
        "negative rate": ([str(bag), "--rate", "-1"], "argument -r/--rate: must be > 0"),
        "rate not a number": ([str(bag), "--rate", "fast"], "argument -r/--rate: expected a number, got 'fast'"),
        "bad remap": ([str(bag), "--remap", "/a=/b"], "argument -m/--remap: expected FROM:=TO"),
        "unknown trigger": ([str(bag), "--answer-topic", "/cmd"], "--trigger-topic /joint_states is not among"),
    }
    for case, (args, message) in cases.items():
        result = run_player(args)
        assert result.returncode == 2, (case, result.stderr)
        assert message in result.stderr, (case, result.stderr)
        assert "Traceback" not in result.stderr, (case, result.stderr)
    usage = run_player(["--help"])
    assert usage.returncode == 0 and "usage: player" in usage.stdout and "--answer-topic" in usage.stdout


def test_a_type_that_is_not_installed_is_skipped(tmp_path: Path) -> None:
    """A topic of an unknown type is skipped with a warning naming it; with nothing else to play, exit 2."""
    bag = tmp_path / "bag.mcap"
    with CheckpointingMcapWriter(bag) as writer:
        schema = writer.register_schema("no_such_msgs/msg/Thing", "ros2msg", b"int32 x\n")
        channel = writer.register_channel("/thing", "cdr", schema, {})
        writer.add_message(channel, T0, b"\x00\x01\x00\x00\x01\x00\x00\x00")
    result = run_player([str(bag), "--no-clock"])
    assert result.returncode == 2, result.stderr
    assert "not playing /thing: type no_such_msgs/msg/Thing is not available" in result.stderr
    assert "nothing to play" in result.stderr and "Traceback" not in result.stderr


def test_run_sh_replay_help_prints_the_players_help() -> None:
    result = subprocess.run(
        ["./run.sh", "--replay", "--help"], cwd=ROOT, env=isolated_env(), capture_output=True, text=True, timeout=240
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "usage: player" in result.stdout and "--wait-for-subscribers" in result.stdout
