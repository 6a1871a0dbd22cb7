"""Read a bag for playback: one MCAP file, or a rosbag2 directory of MCAP files (no ROS import).

A rosbag2 directory (as ``ros2 bag record`` or ``rosbags``' Writer with MCAP storage writes
it) lists its files in ``metadata.yaml`` (``relative_file_paths``); without that file, its
``*.mcap`` files are read in name order. Messages of all files come out merged in log-time
order (recorded order among equal times).

A file with a valid footer and summary is read through its chunk index. A file without one
(a recording that was killed, a file cut at an arbitrary byte) is read as a stream from its
start: every complete record counts, and of a chunk torn at the end of the file the messages
that decompress completely; :attr:`Bag.warnings` then says at which byte the file ends. A
corrupt chunk met while playing is reported through ``on_warning`` and skipped.
"""

from __future__ import annotations

import heapq
import logging
import re
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any, NamedTuple

import yaml
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Schema, Statistics

from .recorded_qos import QosError, RecordedQos, parse_offered_qos_profiles

try:
    import lz4.frame as lz4_frame
except ImportError:  # lz4 chunks are then refused by name
    lz4_frame = None

MCAP_MAGIC = b"\x89MCAP0\r\n"
METADATA_FILE = "metadata.yaml"
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, body length
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression name length
_FOOTER_RECORD = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offset start, crc
_MESSAGE_INDEX_HEAD = struct.Struct("<HI")  # channel id, byte length of the (time, offset) pairs
_TIME_OFFSET = struct.Struct("<QQ")
_SUMMARY_RECORDS = {
    Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel,
    Opcode.STATISTICS: Statistics,
    Opcode.CHUNK_INDEX: ChunkIndex,
}
_LOOSE_RECORDS = {Opcode.MESSAGE, Opcode.SCHEMA, Opcode.CHANNEL}
#: opcodes 0x80 and above are the MCAP spec's user records (skipped); the rest must be known
_KNOWN_OPCODES = {opcode.value for opcode in Opcode}
_USER_OPCODES = 0x80

Warn = Callable[[str], None]


class BagError(Exception):
    """The bag cannot be played; the message names the file and the reason."""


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


@dataclass(frozen=True)
class _Channel:
    topic: str
    message_encoding: str
    schema_id: int
    metadata: dict[str, str]


@dataclass(frozen=True)
class _Block:
    """Records of one file read together: a chunk, or a run of messages outside chunks."""

    offset: int
    length: int
    start_ns: int
    end_ns: int
    is_chunk: bool
    complete: bool = True
    #: the chunk's message index: channel id -> its offset (empty if unknown)
    message_index: dict[int, int] = field(default_factory=dict)
    message_index_length: int = 0


class _UnreadableBlockError(Exception):
    pass


def _type_name(schema_name: str) -> str:
    """``pkg/msg/Type`` from a schema name (``pkg/Type`` gets its ``msg``)."""
    parts = schema_name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else schema_name


def _decompress(compression: str, data: bytes, size: int, complete: bool) -> bytes:
    """A chunk's records; of a torn chunk (``complete`` False) as much as decompresses."""
    if compression == "":
        return data
    if compression == "zstd":
        if complete:
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        try:
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        except zstandard.ZstdError:
            return b""
    if compression == "lz4":
        if lz4_frame is None:
            raise _UnreadableBlockError("lz4 chunk, but the lz4 package is not installed")
        if complete:
            return lz4_frame.decompress(data)
        try:
            return lz4_frame.LZ4FrameDecompressor().decompress(data)
        except RuntimeError:
            return b""
    raise _UnreadableBlockError(f"unsupported chunk compression {compression!r}")


def _chunk_content(body: bytes, complete: bool) -> tuple[int, int, bytes]:
    """(message start time, end time, records) of a Chunk record's body; _UnreadableBlockError if unreadable."""
    if len(body) < _CHUNK_HEAD.size:
        return 0, 0, b""
    start, end, size, crc, name_length = _CHUNK_HEAD.unpack_from(body)
    data_at = _CHUNK_HEAD.size + name_length + 8
    if len(body) < data_at:
        return start, end, b""
    compression = body[_CHUNK_HEAD.size : data_at - 8].decode("utf-8", errors="replace")
    (data_length,) = struct.unpack_from("<Q", body, data_at - 8)
    data = body[data_at : data_at + data_length]
    if complete and len(data) != data_length:
        raise _UnreadableBlockError(f"chunk data is {len(data)} bytes, its header says {data_length}")
    try:
        records = _decompress(compression, data, size, complete)
    except (zstandard.ZstdError, RuntimeError) as error:
        raise _UnreadableBlockError(f"chunk does not decompress: {error}") from None
    if complete and crc != 0 and zlib.crc32(records) != crc:
        raise _UnreadableBlockError("chunk CRC mismatch")
    return start, end, records


def _parse_records(
    buffer: bytes, schemas: dict[int, Schema], channels: dict[int, _Channel]
) -> list[tuple[int, int, int, bytes]]:
    """The messages (log time, publish time, channel id, data) among the complete records of ``buffer``.

    Schema and Channel records met on the way are added to ``schemas`` and ``channels``.
    """
    messages = []
    position, end = 0, len(buffer)
    while position + _RECORD_HEAD.size <= end:
        opcode, length = _RECORD_HEAD.unpack_from(buffer, position)
        body_at = position + _RECORD_HEAD.size
        position = body_at + length
        if position > end:
            break
        if opcode == Opcode.MESSAGE and length >= _MESSAGE_HEAD.size:
            channel_id, _, log_time, publish_time = _MESSAGE_HEAD.unpack_from(buffer, body_at)
            messages.append((log_time, publish_time, channel_id, buffer[body_at + _MESSAGE_HEAD.size : position]))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            stream = ReadDataStream(BytesIO(buffer[body_at:position]))
            try:
                record = Schema.read(stream) if opcode == Opcode.SCHEMA else Channel.read(stream)
            except (McapError, struct.error, UnicodeDecodeError) as error:
                raise _UnreadableBlockError(f"a {Opcode(opcode).name.lower()} record does not parse: {error}") from None
            if isinstance(record, Schema):
                schemas.setdefault(record.id, record)
            else:
                channels.setdefault(
                    record.id, _Channel(record.topic, record.message_encoding, record.schema_id, record.metadata)
                )
    return messages


class McapFile:
    """One MCAP file's channels, blocks and counts, from its summary or, without one, a stream read."""

    def __init__(self, path: Path, warn: Warn):
        self.path = path
        self.size = path.stat().st_size
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, _Channel] = {}
        self.blocks: list[_Block] = []
        self.message_counts: dict[int, int] = {}
        #: where a cut file ends, for the warning; None if the file is complete
        self.cut: str | None = None
        self._warn = warn
        with path.open("rb") as stream:
            if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise BagError(f"{path} is not an MCAP file (it does not start with the MCAP magic bytes)")
            if not self._read_summary(stream):
                self._scan(stream)

    # Opening ----------------------------------------------------------------------------

    def _read_summary(self, stream) -> bool:
        """Take schemas, channels, counts and chunks from the summary; False if there is no usable one."""
        footer_at = self.size - len(MCAP_MAGIC) - _FOOTER_RECORD.size
        if footer_at < len(MCAP_MAGIC):
            return False
        stream.seek(footer_at)
        tail = stream.read(_FOOTER_RECORD.size + len(MCAP_MAGIC))
        if tail[_FOOTER_RECORD.size :] != MCAP_MAGIC:
            return False
        opcode, length, summary_start, _, summary_crc = _FOOTER_RECORD.unpack_from(tail)
        if opcode != Opcode.FOOTER or length != _FOOTER_RECORD.size - _RECORD_HEAD.size:
            return False
        if not len(MCAP_MAGIC) < summary_start < footer_at:
            return False
        stream.seek(summary_start)
        summary = stream.read(footer_at - summary_start)
        if summary_crc != 0 and zlib.crc32(tail[: _FOOTER_RECORD.size - 4], zlib.crc32(summary)) != summary_crc:
            self._warn(f"{self.path}: the summary's CRC does not match; reading the file from its start")
            return False
        found: dict[type, list[Any]] = {kind: [] for kind in _SUMMARY_RECORDS.values()}
        position = 0
        while position + _RECORD_HEAD.size <= len(summary):
            opcode, length = _RECORD_HEAD.unpack_from(summary, position)
            body = summary[position + _RECORD_HEAD.size : position + _RECORD_HEAD.size + length]
            position += _RECORD_HEAD.size + length
            kind = _SUMMARY_RECORDS.get(opcode)
            if kind is None:
                continue
            try:
                found[kind].append(kind.read(ReadDataStream(BytesIO(body))))
            except (McapError, struct.error, UnicodeDecodeError) as error:
                self._warn(f"{self.path}: the summary does not parse ({error}); reading the file from its start")
                return False
        if not found[Statistics] or not found[ChunkIndex]:
            return False
        for schema in found[Schema]:
            self.schemas[schema.id] = schema
        for channel in found[Channel]:
            self.channels[channel.id] = _Channel(
                channel.topic, channel.message_encoding, channel.schema_id, channel.metadata
            )
        self.message_counts = dict(found[Statistics][0].channel_message_counts)
        self.blocks = [
            _Block(
                offset=index.chunk_start_offset,
                length=index.chunk_length,
                start_ns=index.message_start_time,
                end_ns=index.message_end_time,
                is_chunk=True,
                message_index=dict(index.message_index_offsets),
                message_index_length=index.message_index_length,
            )
            for index in found[ChunkIndex]
        ]
        return True

    def _scan(self, stream) -> None:
        """Read the records from the start; note chunks and loose messages; stop at the end or a tear."""
        position = len(MCAP_MAGIC)
        stream.seek(position)
        loose: list[tuple[int, int, int]] = []  # (offset, end, log time) of consecutive loose messages
        while True:
            head = stream.read(_RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                self.cut = (
                    f"ends at byte {self.size} without a footer (after the last complete record)"
                    if not head
                    else f"ends at byte {self.size} inside a record header at byte {position}"
                )
                break
            opcode, length = _RECORD_HEAD.unpack(head)
            record_end = position + _RECORD_HEAD.size + length
            if opcode not in _KNOWN_OPCODES and opcode < _USER_OPCODES:
                self.cut = f"has an unreadable record (opcode {opcode:#04x}) at byte {position}; reading stops there"
                break
            if record_end > self.size:
                self._add_loose(loose)
                self.cut = self._torn(stream, opcode, position, length)
                break
            if opcode in _LOOSE_RECORDS:
                body = stream.read(length)
                if opcode == Opcode.MESSAGE and length >= _MESSAGE_HEAD.size:
                    channel_id, _, log_time, _ = _MESSAGE_HEAD.unpack_from(body)
                    loose.append((position, record_end, log_time))
                    self.message_counts[channel_id] = self.message_counts.get(channel_id, 0) + 1
                else:
                    try:
                        _parse_records(head + body, self.schemas, self.channels)
                    except _UnreadableBlockError as error:
                        self.cut = f"has an unreadable record at byte {position} ({error}); reading stops there"
                        break
            else:
                self._add_loose(loose)
                if opcode == Opcode.CHUNK:
                    self._add_chunk(position, head + stream.read(length), complete=True)
                elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
                    break
                else:
                    stream.seek(record_end)
            position = record_end
        self._add_loose(loose)

    def _torn(self, stream, opcode: int, position: int, length: int) -> str:
        """Take what can be read of the record torn at the end of the file; the description of the cut."""
        stream.seek(position)
        available = stream.read()
        where = (
            f"ends at byte {self.size} inside a record that starts at byte {position} "
            f"and needs {_RECORD_HEAD.size + length} bytes"
        )
        if opcode != Opcode.CHUNK:
            return where
        recovered = self._add_chunk(position, available, complete=False)
        return f"{where} (a chunk: {recovered} complete messages read from its first {len(available)} bytes)"

    def _add_chunk(self, offset: int, record: bytes, complete: bool) -> int:
        """Register the chunk record at ``offset`` as a block; count its messages; their number."""
        try:
            start, end, records = _chunk_content(record[_RECORD_HEAD.size :], complete)
            messages = _parse_records(records, self.schemas, self.channels)
        except _UnreadableBlockError as error:
            self._warn(f"{self.path}: skipping the chunk at byte {offset}: {error}")
            return 0
        if not messages:
            return 0
        for _, _, channel_id, _ in messages:
            self.message_counts[channel_id] = self.message_counts.get(channel_id, 0) + 1
        times = [log_time for log_time, _, _, _ in messages]
        start, end = (start, end) if complete else (min(times), max(times))
        self.blocks.append(_Block(offset, len(record), start, end, is_chunk=True, complete=complete))
        return len(messages)

    def _add_loose(self, loose: list[tuple[int, int, int]]) -> None:
        """Register a run of loose message records as one block and empty ``loose``."""
        if loose:
            times = [log_time for _, _, log_time in loose]
            start = loose[0][0]
            self.blocks.append(_Block(start, loose[-1][1] - start, min(times), max(times), is_chunk=False))
            loose.clear()

    # Reading ----------------------------------------------------------------------------

    def block_messages(self, block: _Block) -> list[tuple[int, int, int, bytes]]:
        """The messages of ``block`` in record order; _UnreadableBlockError if it cannot be read."""
        with self.path.open("rb") as stream:
            stream.seek(block.offset)
            data = stream.read(block.length)
        if len(data) < block.length and block.complete:
            raise _UnreadableBlockError(f"only {len(data)} of its {block.length} bytes are in the file")
        try:
            if block.is_chunk:
                _, _, data = _chunk_content(data[_RECORD_HEAD.size :], block.complete)
            return _parse_records(data, self.schemas, self.channels)
        except struct.error as error:
            raise _UnreadableBlockError(f"malformed records: {error}") from None

    def block_times(self, block: _Block) -> list[tuple[int, int]]:
        """(log time, channel id) of every message of ``block``, from its message index where it has one."""
        if not block.message_index:
            return [(log_time, channel_id) for log_time, _, channel_id, _ in self.block_messages(block)]
        first = min(block.message_index.values())
        with self.path.open("rb") as stream:
            stream.seek(first)
            index = stream.read(block.message_index_length)
        times = []
        position = 0
        while position + _RECORD_HEAD.size + _MESSAGE_INDEX_HEAD.size <= len(index):
            opcode, length = _RECORD_HEAD.unpack_from(index, position)
            body_at = position + _RECORD_HEAD.size
            position = body_at + length
            if opcode != Opcode.MESSAGE_INDEX:
                continue
            channel_id, pairs_length = _MESSAGE_INDEX_HEAD.unpack_from(index, body_at)
            pairs_at = body_at + _MESSAGE_INDEX_HEAD.size
            pairs = index[pairs_at : pairs_at + pairs_length]
            times += [(log_time, channel_id) for log_time, _ in _TIME_OFFSET.iter_unpack(pairs)]
        return times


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

    def _blocks(self, wanted: set[str], first: int, last: int) -> Iterator[tuple[int, _Block]]:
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
            try:
                records = mcap_file.block_messages(item)
            except _UnreadableBlockError as error:
                warn(f"{mcap_file.path}: skipping the chunk at byte {offset}: {error}")
                continue
            for index, (log_time, publish_time, channel_id, data) in enumerate(records):
                topic = self.channel_topics.get((file_index, channel_id))
                if topic in wanted and first <= log_time <= last:
                    heapq.heappush(
                        queue, (log_time, file_index, offset, index, BagMessage(topic, log_time, publish_time, data))
                    )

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
            except _UnreadableBlockError:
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
            type_name = _type_name(schema.name) if schema is not None else str(listed.get("type", ""))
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
