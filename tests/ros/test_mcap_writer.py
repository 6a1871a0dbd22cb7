"""The checkpointing MCAP writer and the full message definitions, read back by independent readers.

Message bytes are made with rosbags' CDR serializer (exact sizes; rclpy's serialize_message
output carries trailing padding that rosbags' strict size check rejects) and cross-checked
with rclpy's deserializer. mcap-ros2-support and rosbags decode from the schema text stored in
the file, which shows the definitions are complete.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from mcap.records import DataEnd, Footer, Header
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from adaptive_force_control_ros.bags.mcap_checkpoint_writer import MCAP0_MAGIC, CheckpointingMcapWriter
from adaptive_force_control_ros.bags.message_definitions import (
    DEFINITION_SEPARATOR,
    MessageDefinitionNotFound,
    field_dependencies,
    full_message_definition,
)

STORE = get_typestore(Stores.ROS2_JAZZY)
RCLPY_CLASSES = {
    "std_msgs/msg/String": String,
    "sensor_msgs/msg/JointState": JointState,
    "geometry_msgs/msg/WrenchStamped": WrenchStamped,
}
TOPICS = {
    "/text": "std_msgs/msg/String",
    "/joints": "sensor_msgs/msg/JointState",
    "/wrench": "geometry_msgs/msg/WrenchStamped",
}
FOOTER_AND_MAGIC = 1 + 8 + 20 + len(MCAP0_MAGIC)


def make_message(msgtype: str, index: int) -> Any:
    """A rosbags message of ``msgtype`` whose content depends on ``index``."""
    types = STORE.types
    header = types["std_msgs/msg/Header"](
        stamp=types["builtin_interfaces/msg/Time"](sec=index, nanosec=7 * index), frame_id=f"frame{index}"
    )
    if msgtype == "std_msgs/msg/String":
        return types[msgtype](data=f"message {index}")
    if msgtype == "sensor_msgs/msg/JointState":
        positions = np.array([0.5 * index, -0.25 * index])
        return types[msgtype](
            header=header, name=["q1", "q2"], position=positions, velocity=np.zeros(2), effort=np.zeros(0)
        )
    vector = types["geometry_msgs/msg/Vector3"]
    wrench = types["geometry_msgs/msg/Wrench"](
        force=vector(x=1.5 * index, y=0.0, z=-2.0), torque=vector(x=0.0, y=0.0, z=index)
    )
    return types[msgtype](header=header, wrench=wrench)


def content(msgtype: str, message: Any) -> tuple:
    """The fields compared across readers (works for rclpy, rosbags and mcap-ros2 message objects)."""
    if msgtype == "std_msgs/msg/String":
        return (message.data,)
    if msgtype == "sensor_msgs/msg/JointState":
        stamp = message.header.stamp
        return (
            stamp.sec,
            stamp.nanosec,
            message.header.frame_id,
            list(message.name),
            [float(x) for x in message.position],
        )
    wrench = message.wrench
    return (message.header.frame_id, float(wrench.force.x), float(wrench.force.z), float(wrench.torque.z))


def open_writer(path: Path, **options: Any) -> tuple[CheckpointingMcapWriter, dict[str, int]]:
    """A writer with one ros2msg schema and cdr channel per topic of TOPICS."""
    writer = CheckpointingMcapWriter(path, **options)
    channels = {}
    for topic, msgtype in TOPICS.items():
        schema = writer.register_schema(msgtype, "ros2msg", full_message_definition(msgtype).encode())
        channels[topic] = writer.register_channel(topic, "cdr", schema, {"offered_qos_profiles": ""})
    return writer, channels


def assert_valid_mcap(path: Path) -> int:
    """Check layout and every CRC (chunk, data section, summary) of a complete file; return its message count."""
    records = list(StreamReader(str(path), validate_crcs=True).records)  # magic at both ends, chunk and data CRCs
    assert isinstance(records[0], Header) and records[0].profile == "ros2"
    assert isinstance(records[-1], Footer)
    assert sum(isinstance(record, DataEnd) for record in records) == 1
    raw = path.read_bytes()
    footer = records[-1]
    footer_crc_end = len(raw) - FOOTER_AND_MAGIC + 1 + 8 + 16
    assert zlib.crc32(raw[footer.summary_start : footer_crc_end]) == footer.summary_crc
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.chunk_count == len(summary.chunk_indexes)
    return summary.statistics.message_count


def read_with_mcap(path: Path) -> list[tuple[str, int, int, tuple]]:
    """(topic, log_time, sequence, content) via mcap's indexed reader, decoded with rclpy."""
    with path.open("rb") as stream:
        return [
            (
                channel.topic,
                message.log_time,
                message.sequence,
                content(schema.name, deserialize_message(message.data, RCLPY_CLASSES[schema.name])),
            )
            for schema, channel, message in make_reader(stream, validate_crcs=True).iter_messages()
        ]


def read_with_mcap_ros2(path: Path) -> list[tuple[str, int, tuple]]:
    """(topic, log_time, content) decoded by mcap-ros2-support from the stored schema text."""
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [
            (channel.topic, message.log_time, content(schema.name, decoded))
            for schema, channel, message, decoded in reader.iter_decoded_messages()
        ]


def read_with_rosbags(path: Path) -> list[tuple[str, int, tuple]]:
    """(topic, log_time, content) decoded by rosbags' AnyReader from the stored schema text."""
    with AnyReader([path]) as reader:
        return [
            (connection.topic, timestamp, content(connection.msgtype, reader.deserialize(raw, connection.msgtype)))
            for connection, timestamp, raw in reader.messages()
        ]


def read_all_readers(path: Path) -> list[tuple[str, int, tuple]]:
    """The file's messages, asserting that all three readers agree on them."""
    via_mcap = read_with_mcap(path)
    via_mcap_ros2 = read_with_mcap_ros2(path)
    via_rosbags = read_with_rosbags(path)
    without_sequence = sorted((topic, time_ns, values) for topic, time_ns, _, values in via_mcap)
    assert sorted(via_mcap_ros2) == without_sequence
    assert sorted(via_rosbags) == without_sequence
    return without_sequence


def test_many_chunks_every_checkpoint_valid_and_all_readers_agree(tmp_path: Path) -> None:
    """After every flush a copy of the file is complete; at the end all readers see every message."""
    writer, channels = open_writer(tmp_path / "run.mcap", chunk_bytes=1024, chunk_seconds=60.0)
    expected = []
    checkpoints = 0
    for index in range(240):
        topic = list(TOPICS)[index % len(TOPICS)]
        message = make_message(TOPICS[topic], index)
        log_time = 1_000_000_000 + index * 1_000_000
        chunks_before = writer.chunk_count
        writer.add_message(channels[topic], log_time, STORE.serialize_cdr(message, TOPICS[topic]))
        expected.append((topic, log_time, content(TOPICS[topic], message)))
        if writer.chunk_count != chunks_before:
            checkpoints += 1
            snapshot = tmp_path / f"snapshot{checkpoints}.mcap"
            shutil.copyfile(writer.path, snapshot)
            assert assert_valid_mcap(snapshot) == index + 1
            assert read_all_readers(snapshot) == sorted(expected)
    writer.close()
    writer.close()
    assert checkpoints >= 20
    assert assert_valid_mcap(writer.path) == len(expected)
    assert read_all_readers(writer.path) == sorted(expected)
    sequences = {}
    for topic, _, sequence, _ in read_with_mcap(writer.path):
        sequences.setdefault(topic, []).append(sequence)
    assert all(numbers == list(range(1, len(numbers) + 1)) for numbers in sequences.values())


def test_metadata_records_between_chunks_are_indexed_and_survive_every_checkpoint(tmp_path: Path) -> None:
    """Metadata written at any time is in the file at once (valid, indexed) and does not disturb the messages."""
    writer, channels = open_writer(tmp_path / "meta.mcap", chunk_bytes=1024, chunk_seconds=60.0)
    expected = []
    written = {}
    for index in range(60):
        topic = list(TOPICS)[index % len(TOPICS)]
        message = make_message(TOPICS[topic], index)
        writer.add_message(channels[topic], 1000 + index, STORE.serialize_cdr(message, TOPICS[topic]))
        expected.append((topic, 1000 + index, content(TOPICS[topic], message)))
        if index % 20 == 5:
            name = f"entry{index}"
            written[name] = {"node": f"/node{index}", "yaml": f"gain: {index}.5\nnames: [a, 'b: c']\n"}
            writer.add_metadata(name, written[name])
            snapshot = tmp_path / f"meta{index}.mcap"
            shutil.copyfile(writer.path, snapshot)
            assert_valid_mcap(snapshot)
            with snapshot.open("rb") as stream:
                reader = make_reader(stream)
                assert {m.name: m.metadata for m in reader.iter_metadata()} == written
                assert reader.get_summary().statistics.metadata_count == len(written)
    writer.close()
    assert assert_valid_mcap(writer.path) == len(expected)
    assert read_all_readers(writer.path) == sorted(expected)
    streamed = [r for r in StreamReader(str(writer.path), validate_crcs=True).records if type(r).__name__ == "Metadata"]
    assert {record.name: record.metadata for record in streamed} == written
    with writer.path.open("rb") as stream:
        assert {m.name: m.metadata for m in make_reader(stream).iter_metadata()} == written


def test_time_bound_flush_and_empty_file(tmp_path: Path) -> None:
    """A new file is already valid; flush_if_due writes a chunk once chunk_seconds have passed."""
    writer, channels = open_writer(tmp_path / "timed.mcap", chunk_seconds=0.05)
    assert assert_valid_mcap(writer.path) == 0
    writer.add_message(
        channels["/text"], 5, STORE.serialize_cdr(make_message("std_msgs/msg/String", 1), "std_msgs/msg/String")
    )
    assert not writer.flush_if_due()
    time.sleep(0.06)
    assert writer.flush_if_due()
    assert assert_valid_mcap(writer.path) == 1
    writer.close()
    with pytest.raises(ValueError, match="closed"):
        writer.add_message(channels["/text"], 6, b"")


def test_refuses_to_overwrite_when_asked(tmp_path: Path) -> None:
    """overwrite=False leaves an existing file alone."""
    existing = tmp_path / "existing.mcap"
    existing.write_bytes(b"keep")
    with pytest.raises(FileExistsError):
        CheckpointingMcapWriter(existing, overwrite=False)
    assert existing.read_bytes() == b"keep"


CHILD_WRITER = textwrap.dedent(
    """
    import sys, time
    from rosbags.typesys import Stores, get_typestore
    from adaptive_force_control_ros.bags.mcap_checkpoint_writer import CheckpointingMcapWriter
    from adaptive_force_control_ros.bags.message_definitions import full_message_definition

    store = get_typestore(Stores.ROS2_JAZZY)
    text_type = "std_msgs/msg/String"
    writer = CheckpointingMcapWriter(sys.argv[1], chunk_seconds=0.2)
    schema = writer.register_schema(text_type, "ros2msg", full_message_definition(text_type).encode())
    channel = writer.register_channel("/counter", "cdr", schema, {"offered_qos_profiles": ""})
    count = 0
    while True:
        count += 1
        now = time.time_ns()
        writer.add_message(channel, now, store.serialize_cdr(store.types[text_type](data=str(count)), text_type))
        print(count, now, flush=True)
        time.sleep(0.001)
    """
)


def test_sigkill_mid_stream_loses_at_most_the_open_chunk(tmp_path: Path) -> None:
    """A writer killed with SIGKILL leaves a file every reader opens, holding all messages up to its last flush."""
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen([sys.executable, "-c", CHILD_WRITER, str(path)], stdout=subprocess.PIPE, text=True)
    try:
        first_line_at = None
        while first_line_at is None or time.monotonic() - first_line_at < 1.5:
            line = child.stdout.readline()
            assert line, "the writer process ended early"
            first_line_at = first_line_at or time.monotonic()
        os.kill(child.pid, signal.SIGKILL)
        last_count, last_time = (int(field) for field in ([line, *child.stdout.readlines()][-1]).split())
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == -signal.SIGKILL
    stored = read_all_readers(path)
    assert_valid_mcap(path)
    counts = [int(values[0]) for _, _, values in stored]
    assert counts == list(range(1, len(counts) + 1)), "the file holds a gap-free prefix of what was written"
    lost_seconds = (last_time - stored[-1][1]) * 1e-9
    print(f"SIGKILL: {len(counts)} of {last_count} messages kept, {lost_seconds:.3f} s of writing lost")
    assert len(counts) > 0.5 * last_count
    assert lost_seconds < 0.5


def test_joint_state_definition_has_each_dependency_once() -> None:
    """JointState: its own .msg text, then std_msgs/Header and builtin_interfaces/Time, each once."""
    text = full_message_definition("sensor_msgs/msg/JointState")
    own_text = (
        Path(os.environ["AMENT_PREFIX_PATH"].split(os.pathsep)[0]) / "share/sensor_msgs/msg/JointState.msg"
    ).read_text()
    assert text.startswith(own_text)
    assert text.splitlines().count(DEFINITION_SEPARATOR) == 2
    assert len(DEFINITION_SEPARATOR) == 80 and set(DEFINITION_SEPARATOR) == {"="}
    assert text.count("MSG: std_msgs/Header\n") == 1
    assert text.count("MSG: builtin_interfaces/Time\n") == 1
    assert f"{DEFINITION_SEPARATOR}\nMSG: std_msgs/Header\n" in text


def test_wrench_stamped_definition_in_first_use_order() -> None:
    """WrenchStamped: Header, Time, Wrench, Vector3 (used twice, included once)."""
    text = full_message_definition("geometry_msgs/WrenchStamped")
    names = [line.removeprefix("MSG: ") for line in text.splitlines() if line.startswith("MSG: ")]
    assert names == ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Wrench", "geometry_msgs/Vector3"]


def test_field_type_rules(tmp_path: Path) -> None:
    """Bare types are the same package (Header is std_msgs); bounds, arrays, constants and comments are handled."""
    msg_text = textwrap.dedent(
        """
        # a comment naming other_msgs/Ignored
        uint8 MODE_FAST=1
        Header header
        Part[<=3] parts
        string<=10 label
        wstring[2] wide
        other_msgs/Leaf[] leaves  # trailing comment
        Part spare
        float64[3] values 1.0
        """
    )
    assert field_dependencies(msg_text, "demo_msgs") == ["std_msgs/Header", "demo_msgs/Part", "other_msgs/Leaf"]
    share = tmp_path / "share"
    for package, name, body in (
        ("demo_msgs", "Thing", msg_text),
        ("demo_msgs", "Part", "other_msgs/Leaf leaf\n"),
        ("other_msgs", "Leaf", "float32 weight\n"),
        ("std_msgs", "Header", "string frame_id\n"),
    ):
        (share / package / "msg").mkdir(parents=True, exist_ok=True)
        (share / package / "msg" / f"{name}.msg").write_text(body)
    text = full_message_definition("demo_msgs/msg/Thing", prefixes=[str(tmp_path / "missing"), str(tmp_path)])
    names = [line.removeprefix("MSG: ") for line in text.splitlines() if line.startswith("MSG: ")]
    assert names == ["std_msgs/Header", "demo_msgs/Part", "other_msgs/Leaf"]


def test_unknown_type_error_names_type_and_places(tmp_path: Path) -> None:
    """A missing definition names the type and every file tried; a missing dependency names its parent."""
    with pytest.raises(MessageDefinitionNotFound, match="nonexistent_msgs/Thing") as missing:
        full_message_definition("nonexistent_msgs/msg/Thing", prefixes=[str(tmp_path)])
    assert str(tmp_path / "share/nonexistent_msgs/msg/Thing.msg") in str(missing.value)
    (tmp_path / "share/demo_msgs/msg").mkdir(parents=True)
    (tmp_path / "share/demo_msgs/msg/Outer.msg").write_text("Inner inner\n")
    with pytest.raises(MessageDefinitionNotFound, match=r"demo_msgs/Inner.*a dependency of demo_msgs/Outer"):
        full_message_definition("demo_msgs/Outer", prefixes=[str(tmp_path)])
    with pytest.raises(ValueError, match="not a message type name"):
        full_message_definition("Outer")
