"""The bag reader of the bag tools (bags/bag_reading, ROS-free) against the mcap library's reader.

Bags written by the recorder's writer with small chunks (so many blocks), topics interleaved and
log times partly out of order (so chunks overlap in time): any subset of topics comes out in
log-time order with the same payloads as mcap's own reader gives, whether read through the
chunks' message indexes or record by record (a file whose indexes are damaged).
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from mcap.reader import make_reader

from adaptive_force_control_ros.bags.bag_reading import open_bag
from adaptive_force_control_ros.bags.mcap_checkpoint_writer import CheckpointingMcapWriter

TOPICS = ("/joint_states", "/ft_sensor/wrench", "/clock", "/adaptive_controller/signals")


def write_bag(path: Path, messages: int, shuffled: float) -> None:
    """``messages`` per topic, 5 ms apart, a ``shuffled`` share of them logged up to 40 ms early or late."""
    order = random.Random(17)
    with CheckpointingMcapWriter(path, chunk_bytes=2048) as writer:
        schema = writer.register_schema("test_msgs/msg/Payload", "ros2msg", b"uint8[] data")
        channels = [writer.register_channel(topic, "cdr", schema) for topic in TOPICS]
        for index in range(messages):
            for number, channel in enumerate(channels):
                log_time = 1_000_000_000 + index * 5_000_000 + number * 1_000
                if order.random() < shuffled:
                    log_time += order.randint(-8, 8) * 5_000_000 + 100 + index  # still unique
                writer.add_message(channel, log_time, f"{TOPICS[number]} {index}".encode() * (1 + number))


def mcap_library_messages(path: Path, topics: list[str]) -> list[tuple[str, int, bytes]]:
    with path.open("rb") as stream:
        return [
            (channel.topic, message.log_time, message.data)
            for _, channel, message in make_reader(stream).iter_messages(topics=topics, log_time_order=True)
        ]


@pytest.mark.parametrize("shuffled", [0.0, 0.1], ids=["in order", "partly out of order"])
@pytest.mark.parametrize("topics", [TOPICS, TOPICS[:2], TOPICS[3:]], ids=["all", "two", "one"])
def test_a_subset_of_topics_comes_out_as_the_mcap_library_reads_it(
    tmp_path: Path, topics: tuple[str, ...], shuffled: float
) -> None:
    path = tmp_path / "bag.mcap"
    write_bag(path, 300, shuffled)
    bag = open_bag(path)
    assert len(bag.files[0].blocks) > 10 and all(block.message_index for block in bag.files[0].blocks)
    read = [(message.topic, message.log_time_ns, message.data) for message in bag.messages(topics)]
    assert read == mcap_library_messages(path, list(topics))
    assert len(read) == 300 * len(topics)


def test_a_damaged_message_index_is_not_trusted(tmp_path: Path) -> None:
    """Message indexes whose offsets point elsewhere: the chunk's records are read one by one instead."""
    path = tmp_path / "bag.mcap"
    write_bag(path, 200, 0.0)
    expected = mcap_library_messages(path, list(TOPICS[:2]))
    bag = open_bag(path)
    data = bytearray(path.read_bytes())
    for block in bag.files[0].blocks:
        for at in block.message_index.values():
            data[at + 9 + 6 + 8] ^= 0x01  # the first (time, offset) pair's offset, one byte off
    path.write_bytes(bytes(data))
    read = [(message.topic, message.log_time_ns, message.data) for message in open_bag(path).messages(TOPICS[:2])]
    assert read == expected
