"""Read a bag for playback: one MCAP file, or a rosbag2 directory of MCAP files (no ROS import).

A rosbag2 directory (as ``ros2 bag record`` or ``rosbags``' Writer with MCAP storage writes
it) lists its files in ``metadata.yaml`` (``relative_file_paths``); without that file, its
``*.mcap`` files are read in name order. Messages of all files come out merged in log-time
order (recorded order among equal times). Each file is read by ``mcap_file`` (through its
index, or as a stream when it was cut); :attr:`Bag.warnings` says what was cut where. A
corrupt chunk met while playing is reported through ``on_warning`` and skipped.
"""

from __future__ import annotations

import heapq
import logging
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from adaptive_force_control_ros.bags.cdr_messages import CdrError, Decoder, decoder
from adaptive_force_control_ros.bags.mcap_file import (
    BagError,
    Block,
    McapFile,
    UnreadableBlockError,
    Warn,
    type_name_of,
)
from adaptive_force_control_ros.bags.recorded_qos import QosError, RecordedQos, parse_offered_qos_profiles

METADATA_FILE = "metadata.yaml"


class BagMessage(NamedTuple):
    """One recorded message: its topic, times (ns) and serialized payload."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass
class TopicInfo:
    """A topic of the bag: type (``pkg/msg/Type``, empty if the bag does not say), counts, recorded QoS."""

    name: str
    type_name: str
    message_encoding: str
    message_count: int = 0
    offered_qos: list[RecordedQos] = field(default_factory=list)


@dataclass
class Bag:
    """A bag's files and topics, and its messages in log-time order."""

    path: Path
    files: list[McapFile]
    topics: dict[str, TopicInfo]
    #: problems met while opening (a cut file: where it ends); also passed to ``on_warning``
    warnings: list[str]
    #: (file index, channel id) -> topic, for the channels whose messages are played
    channel_topics: dict[tuple[int, int], str]
    start_ns: int
    end_ns: int

    @property
    def message_count(self) -> int:
        return sum(topic.message_count for topic in self.topics.values())

    @property
    def duration_ns(self) -> int:
        return self.end_ns - self.start_ns

    def window(self, start_offset_s: float = 0.0, duration_s: float | None = None) -> tuple[int, int]:
        """Log times [first, last] (ns, inclusive) of ``duration_s`` after ``start_offset_s`` into the bag."""
        first = self.start_ns + round(start_offset_s * 1e9)
        last = self.end_ns if duration_s is None else min(self.end_ns, first + round(duration_s * 1e9))
        return first, last

    def _selected(self, topics: Iterable[str] | None) -> set[str]:
        wanted = set(self.topics) if topics is None else set(topics)
        unknown = sorted(wanted - set(self.topics))
        if unknown:
            raise BagError(f"{self.path} has no topic {', '.join(unknown)} (it has {', '.join(sorted(self.topics))})")
        return wanted

    def _blocks(self, wanted: set[str], first: int, last: int) -> Iterator[tuple[int, Block]]:
        """(file index, block) of the blocks that may hold messages of ``wanted`` between first and last."""
        for file_index, mcap_file in enumerate(self.files):
            channel_ids = {
                channel_id
                for (index, channel_id), topic in self.channel_topics.items()
                if index == file_index and topic in wanted
            }
            for block in mcap_file.blocks:
                if block.end_ns < first or block.start_ns > last:
                    continue
                if block.message_index and not channel_ids & block.message_index.keys():
                    continue
                yield file_index, block

    def messages(
        self,
        topics: Iterable[str] | None = None,
        first_ns: int | None = None,
        last_ns: int | None = None,
        on_warning: Warn | None = None,
    ) -> Iterator[BagMessage]:
        """The messages of ``topics`` (all if None) logged in [first_ns, last_ns], in log-time order."""
        warn = on_warning or _log_warning
        wanted = self._selected(topics)
        first = self.start_ns if first_ns is None else first_ns
        last = self.end_ns if last_ns is None else last_ns
        # A block enters the queue at its first log time; it is read when nothing earlier is left,
        # so the messages leave in log-time order (ties: file, then record order).
        queue: list[tuple[int, int, int, int, Any]] = [
            (block.start_ns, file_index, block.offset, -1, block)
            for file_index, block in self._blocks(wanted, first, last)
        ]
        heapq.heapify(queue)
        while queue:
            _, file_index, offset, order, item = heapq.heappop(queue)
            if order >= 0:
                yield item
                continue
            mcap_file = self.files[file_index]
            channels = {
                channel: topic for (index, channel), topic in self.channel_topics.items() if index == file_index
            }
            wanted_channels = {channel for channel, topic in channels.items() if topic in wanted}
            try:
                records = mcap_file.block_messages(item, wanted_channels)
            except UnreadableBlockError as error:
                warn(f"{mcap_file.path}: skipping the chunk at byte {offset}: {error}")
                continue
            selected = [
                (log_time, index, BagMessage(channels[channel_id], log_time, publish_time, data))
                for index, (log_time, publish_time, channel_id, data) in enumerate(records)
                if first <= log_time <= last
            ]
            if not selected:
                continue
            times = [log_time for log_time, _, _ in selected]
            if (not queue or queue[0][0] > times[-1]) and times == sorted(times):
                # in order, and all before anything else queued: what the queue would give, one by one
                for _, _, message in selected:
                    yield message
                continue
            for log_time, index, message in selected:
                heapq.heappush(queue, (log_time, file_index, offset, index, message))

    def decoder(self, topic: str, type_name: str | None = None) -> Decoder:
        """What decodes the payloads of ``topic`` (``cdr_messages.decoder``); BagError if the topic is not
        CDR, is not of ``type_name`` (when given), or its type cannot be decoded."""
        info = self.topics.get(topic)
        if info is None:
            raise BagError(f"{self.path} has no message on {topic}")
        if info.message_encoding != "cdr" or (type_name is not None and info.type_name != type_name):
            raise BagError(
                f"{self.path}: {topic} is {info.type_name or 'of no known type'} ({info.message_encoding}); "
                f"expected {type_name or 'a type'} in cdr"
            )
        (file_index, channel_id) = next(key for key, name in self.channel_topics.items() if name == topic)
        mcap_file = self.files[file_index]
        schema = mcap_file.schemas.get(mcap_file.channels[channel_id].schema_id)
        try:
            if schema is None:
                return decoder(info.type_name)
            return decoder(info.type_name, schema.encoding, schema.data)
        except CdrError as error:
            raise BagError(f"{self.path}: {topic}: {error}") from None

    def count_messages(
        self, topics: Iterable[str] | None = None, first_ns: int | None = None, last_ns: int | None = None
    ) -> int:
        """How many messages :meth:`messages` yields for the same arguments (from message indexes if any)."""
        wanted = self._selected(topics)
        first = self.start_ns if first_ns is None else first_ns
        last = self.end_ns if last_ns is None else last_ns
        if first <= self.start_ns and last >= self.end_ns:
            return sum(self.topics[topic].message_count for topic in wanted)
        count = 0
        for file_index, block in self._blocks(wanted, first, last):
            try:
                times = self.files[file_index].block_times(block)
            except UnreadableBlockError:
                continue
            count += sum(
                1
                for log_time, channel_id in times
                if first <= log_time <= last and self.channel_topics.get((file_index, channel_id)) in wanted
            )
        return count


def _log_warning(text: str) -> None:
    logging.getLogger(__name__).warning(text)


def _natural_key(path: Path) -> list[Any]:
    """bag_2.mcap before bag_10.mcap."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def _directory_files(directory: Path, warn: Warn) -> tuple[list[Path], dict[str, dict[str, Any]]]:
    """The MCAP files of a rosbag2 directory and its metadata.yaml topic metadata (name -> entry)."""
    metadata_path = directory / METADATA_FILE
    on_disk = sorted(directory.glob("*.mcap"), key=_natural_key)
    if not metadata_path.is_file():
        if not on_disk:
            raise BagError(f"{directory} is a directory without {METADATA_FILE} or any .mcap file")
        return on_disk, {}
    try:
        info = yaml.safe_load(metadata_path.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
    except (yaml.YAMLError, TypeError, KeyError) as error:
        raise BagError(f"{metadata_path}: not a rosbag2 metadata file ({error})") from None
    storage = info.get("storage_identifier", "mcap")
    if storage != "mcap":
        raise BagError(f"{directory} stores its messages in {storage!r}; this player reads MCAP storage only")
    if info.get("compression_format") and info.get("compression_mode"):
        raise BagError(
            f"{directory} is compressed ({info['compression_mode']} mode, {info['compression_format']}); "
            "this player reads uncompressed bags (MCAP's own chunk compression is fine)"
        )
    listed = info.get("relative_file_paths") or []
    files = []
    for name in listed:
        candidates = [directory / name, directory.parent / name, directory / Path(name).name]
        found = next((path for path in candidates if path.is_file()), None)
        if found is None:
            raise BagError(f"{metadata_path} lists {name}, which is not in {directory}")
        files.append(found)
    if not files:
        files = on_disk
    unlisted = [path.name for path in on_disk if path not in files]
    if unlisted:
        warn(f"{directory}: not playing {', '.join(unlisted)}: {METADATA_FILE} does not list them")
    topics = {}
    for entry in info.get("topics_with_message_count") or []:
        metadata = entry.get("topic_metadata") or {}
        if "name" in metadata:
            topics[metadata["name"]] = metadata
    return files, topics


def _offered_qos(value: Any, where: str, warn: Warn) -> list[RecordedQos]:
    try:
        return parse_offered_qos_profiles(value, where)
    except QosError as error:
        warn(f"{error}; the topic is played with the default QoS")
        return []


def open_bag(path: str | Path, on_warning: Warn | None = None) -> Bag:
    """Open an ``.mcap`` file or a rosbag2 directory; BagError if it does not exist, is no MCAP or is empty."""
    warn = on_warning or _log_warning
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    warnings: list[str] = []

    def note(text: str) -> None:
        warnings.append(text)
        warn(text)

    paths, directory_topics = _directory_files(path, note) if path.is_dir() else ([path], {})
    files = [McapFile(file_path, note) for file_path in paths]
    topics: dict[str, TopicInfo] = {}
    channel_topics: dict[tuple[int, int], str] = {}
    for file_index, mcap_file in enumerate(files):
        if mcap_file.cut is not None:
            played = sum(mcap_file.message_counts.values())
            note(f"{mcap_file.path} {mcap_file.cut}: the recording was cut there; {played} complete messages before it")
        for channel_id, channel in mcap_file.channels.items():
            schema = mcap_file.schemas.get(channel.schema_id)
            listed = directory_topics.get(channel.topic, {})
            type_name = type_name_of(schema.name) if schema is not None else str(listed.get("type", ""))
            topic = topics.get(channel.topic)
            if topic is None:
                offered = _offered_qos(listed.get("offered_qos_profiles"), f"{path}: {channel.topic}", note)
                topic = TopicInfo(channel.topic, type_name, channel.message_encoding, 0, offered)
                topics[channel.topic] = topic
            elif (topic.type_name, topic.message_encoding) != (type_name, channel.message_encoding):
                note(
                    f"{mcap_file.path}: channel {channel_id} of {channel.topic} is {type_name} "
                    f"({channel.message_encoding}), not {topic.type_name} ({topic.message_encoding}) as before; "
                    "its messages are not played"
                )
                continue
            if not topic.offered_qos:
                topic.offered_qos = _offered_qos(
                    channel.metadata.get("offered_qos_profiles"), f"{mcap_file.path}: {channel.topic}", note
                )
            topic.message_count += mcap_file.message_counts.get(channel_id, 0)
            channel_topics[(file_index, channel_id)] = channel.topic
    blocks = [block for mcap_file in files for block in mcap_file.blocks]
    if not blocks or not any(topic.message_count for topic in topics.values()):
        raise BagError(f"{path} holds no messages")
    return Bag(
        path=path,
        files=files,
        topics={name: topic for name, topic in topics.items() if topic.message_count},
        warnings=warnings,
        channel_topics=channel_topics,
        start_ns=min(block.start_ns for block in blocks),
        end_ns=max(block.end_ns for block in blocks),
    )
