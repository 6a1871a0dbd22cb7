"""One MCAP file read for playback, record by record (no ROS import).

A file with a valid footer and summary is read through its chunk index. A file without one
(a recording that was killed, a file cut at an arbitrary byte) is read as a stream from its
start: every complete record counts, and of a chunk torn at the end of the file the messages
that decompress completely; ``McapFile.warnings`` then say at which byte the file ends.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Container
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Schema, Statistics

from adaptive_force_control_ros.bags.mcap_records import (
    MESSAGE_HEAD,
    MESSAGE_INDEX_HEAD,
    RECORD_HEAD,
    TIME_OFFSET,
    ChannelInfo,
    UnreadableBlockError,
    chunk_content,
    indexed_messages,
    parse_records,
)

MCAP_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_RECORD = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offset start, crc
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


@dataclass(frozen=True)
class Block:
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


def type_name_of(schema_name: str) -> str:
    """``pkg/msg/Type`` from a schema name (``pkg/Type`` gets its ``msg``)."""
    parts = schema_name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else schema_name


class McapFile:
    """One MCAP file's channels, blocks and counts, from its summary or, without one, a stream read."""

    def __init__(self, path: Path, warn: Warn):
        self.path = path
        self.size = path.stat().st_size
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self.blocks: list[Block] = []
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
        if opcode != Opcode.FOOTER or length != _FOOTER_RECORD.size - RECORD_HEAD.size:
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
        while position + RECORD_HEAD.size <= len(summary):
            opcode, length = RECORD_HEAD.unpack_from(summary, position)
            body = summary[position + RECORD_HEAD.size : position + RECORD_HEAD.size + length]
            position += RECORD_HEAD.size + length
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
            self.channels[channel.id] = ChannelInfo(
                channel.topic, channel.message_encoding, channel.schema_id, channel.metadata
            )
        self.message_counts = dict(found[Statistics][0].channel_message_counts)
        self.blocks = [
            Block(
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
            head = stream.read(RECORD_HEAD.size)
            if len(head) < RECORD_HEAD.size:
                self.cut = (
                    f"ends at byte {self.size} without a footer (after the last complete record)"
                    if not head
                    else f"ends at byte {self.size} inside a record header at byte {position}"
                )
                break
            opcode, length = RECORD_HEAD.unpack(head)
            record_end = position + RECORD_HEAD.size + length
            if opcode not in _KNOWN_OPCODES and opcode < _USER_OPCODES:
                self.cut = f"has an unreadable record (opcode {opcode:#04x}) at byte {position}; reading stops there"
                break
            if record_end > self.size:
                self._add_loose(loose)
                self.cut = self._torn(stream, opcode, position, length)
                break
            if opcode in _LOOSE_RECORDS:
                body = stream.read(length)
                if opcode == Opcode.MESSAGE and length >= MESSAGE_HEAD.size:
                    channel_id, _, log_time, _ = MESSAGE_HEAD.unpack_from(body)
                    loose.append((position, record_end, log_time))
                    self.message_counts[channel_id] = self.message_counts.get(channel_id, 0) + 1
                else:
                    try:
                        parse_records(head + body, self.schemas, self.channels)
                    except UnreadableBlockError as error:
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
            f"and needs {RECORD_HEAD.size + length} bytes"
        )
        if opcode != Opcode.CHUNK:
            return where
        recovered = self._add_chunk(position, available, complete=False)
        return f"{where} (a chunk: {recovered} complete messages read from its first {len(available)} bytes)"

    def _add_chunk(self, offset: int, record: bytes, complete: bool) -> int:
        """Register the chunk record at ``offset`` as a block; count its messages; their number."""
        try:
            start, end, records = chunk_content(record[RECORD_HEAD.size :], complete)
            messages = parse_records(records, self.schemas, self.channels)
        except UnreadableBlockError as error:
            self._warn(f"{self.path}: skipping the chunk at byte {offset}: {error}")
            return 0
        if not messages:
            return 0
        for _, _, channel_id, _ in messages:
            self.message_counts[channel_id] = self.message_counts.get(channel_id, 0) + 1
        times = [log_time for log_time, _, _, _ in messages]
        start, end = (start, end) if complete else (min(times), max(times))
        self.blocks.append(Block(offset, len(record), start, end, is_chunk=True, complete=complete))
        return len(messages)

    def _add_loose(self, loose: list[tuple[int, int, int]]) -> None:
        """Register a run of loose message records as one block and empty ``loose``."""
        if loose:
            times = [log_time for _, _, log_time in loose]
            start = loose[0][0]
            self.blocks.append(Block(start, loose[-1][1] - start, min(times), max(times), is_chunk=False))
            loose.clear()

    # Reading ----------------------------------------------------------------------------

    def block_messages(
        self, block: Block, channel_ids: Container[int] | None = None
    ) -> list[tuple[int, int, int, bytes]]:
        """The messages of ``block`` (of ``channel_ids`` only, if given) in record order; UnreadableBlockError
        if it cannot be read."""
        with self.path.open("rb") as stream:
            stream.seek(block.offset)
            data = stream.read(block.length)
        if len(data) < block.length and block.complete:
            raise UnreadableBlockError(f"only {len(data)} of its {block.length} bytes are in the file")
        try:
            if block.is_chunk:
                _, _, data = chunk_content(data[RECORD_HEAD.size :], block.complete)
                if channel_ids is not None and block.message_index and block.complete:
                    indexed = indexed_messages(data, self._indexed_offsets(block, channel_ids), channel_ids)
                    if indexed is not None:
                        return indexed
            return parse_records(data, self.schemas, self.channels, channel_ids)
        except struct.error as error:
            raise UnreadableBlockError(f"malformed records: {error}") from None

    def _indexed_offsets(self, block: Block, channel_ids: Container[int]) -> list[int] | None:
        """Where the messages of ``channel_ids`` are among the chunk's records, in record order, from the
        chunk's message index; None if the index is not what the summary says."""
        first = min(block.message_index.values())
        with self.path.open("rb") as stream:
            stream.seek(first)
            index = stream.read(block.message_index_length)
        offsets: list[int] = []
        for channel_id, at in block.message_index.items():
            if channel_id not in channel_ids:
                continue
            position = at - first
            if position + RECORD_HEAD.size + MESSAGE_INDEX_HEAD.size > len(index):
                return None
            opcode, _ = RECORD_HEAD.unpack_from(index, position)
            indexed_channel, pairs_length = MESSAGE_INDEX_HEAD.unpack_from(index, position + RECORD_HEAD.size)
            pairs_at = position + RECORD_HEAD.size + MESSAGE_INDEX_HEAD.size
            pairs = index[pairs_at : pairs_at + pairs_length]
            if opcode != Opcode.MESSAGE_INDEX or indexed_channel != channel_id or len(pairs) % TIME_OFFSET.size:
                return None
            offsets += [offset for _, offset in TIME_OFFSET.iter_unpack(pairs)]
        offsets.sort()
        return offsets

    def block_times(self, block: Block) -> list[tuple[int, int]]:
        """(log time, channel id) of every message of ``block``, from its message index where it has one."""
        if not block.message_index:
            return [(log_time, channel_id) for log_time, _, channel_id, _ in self.block_messages(block)]
        first = min(block.message_index.values())
        with self.path.open("rb") as stream:
            stream.seek(first)
            index = stream.read(block.message_index_length)
        times = []
        position = 0
        while position + RECORD_HEAD.size + MESSAGE_INDEX_HEAD.size <= len(index):
            opcode, length = RECORD_HEAD.unpack_from(index, position)
            body_at = position + RECORD_HEAD.size
            position = body_at + length
            if opcode != Opcode.MESSAGE_INDEX:
                continue
            channel_id, pairs_length = MESSAGE_INDEX_HEAD.unpack_from(index, body_at)
            pairs_at = body_at + MESSAGE_INDEX_HEAD.size
            pairs = index[pairs_at : pairs_at + pairs_length]
            times += [(log_time, channel_id) for log_time, _ in TIME_OFFSET.iter_unpack(pairs)]
        return times
