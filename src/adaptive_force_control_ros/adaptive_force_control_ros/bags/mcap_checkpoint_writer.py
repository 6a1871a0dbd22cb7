"""An MCAP writer whose file is a complete, valid MCAP after every chunk it writes.

The stock ``mcap.writer.Writer`` keeps the open chunk in memory and writes the summary and
footer only in ``finish()``: a process killed before that leaves a file no indexed reader
opens. This writer instead rewrites the tail of the file after each chunk. The file is
always laid out as::

    magic, Header, (Chunk, MessageIndex... | Metadata)..., DataEnd,
    Schema..., Channel..., Statistics, MetadataIndex..., ChunkIndex..., SummaryOffset..., Footer, magic

and a flush writes, at the offset where the previous DataEnd started, the new Chunk and its
MessageIndex records followed by a fresh DataEnd, summary, summary offsets, Footer and magic,
all built in memory first and written with one ``pwrite``. Schemas and channels go into the
chunk that first uses them (and into every summary). A chunk is flushed when its
uncompressed size exceeds ``chunk_bytes``, when ``chunk_seconds`` (wall clock) have passed
since its first message (checked on every ``add_message`` and by ``flush_if_due()``), and
on ``close()``. A crash therefore loses at most the open chunk. A Metadata record (named
key-value strings, e.g. a node's parameters) is written at once, with its own checkpoint.

The one window in which a kill can still corrupt the file is that single write call: it
overwrites the previous tail, so a process that dies while the kernel is copying it (a
fatal signal can cut a large write short) may leave new chunk bytes without a matching
footer. The window lasts as long as copying one chunk plus the summary into the page cache
(well under a millisecond for the default sizes). Data handed to the kernel survives a
killed process; with ``fsync=True`` each checkpoint is also forced to disk, so it survives
a power loss, at the cost of one ``fsync`` per chunk.

The summary grows by one ChunkIndex record (about 100 bytes) per chunk and is rewritten
on every flush, so a very long recording with small chunks rewrites a summary of a few
megabytes each time; CPU cost stays small because ChunkIndex records are serialized once.

Chunk CRCs, the data-section CRC and the summary CRC are all computed (running CRCs, cheap).
Not thread-safe: call it from one thread.
"""

from __future__ import annotations

import os
import struct
import time
import zlib
from pathlib import Path
from types import TracebackType

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MCAP0_MAGIC = b"\x89MCAP0\r\n"
LIBRARY = "adaptive_force_control_ros.bags.mcap_checkpoint_writer"
DEFAULT_CHUNK_BYTES = 256 * 1024
DEFAULT_CHUNK_SECONDS = 0.5
_FOOTER_BODY_LENGTH = 8 + 8 + 4
_ZSTD_LEVEL = 3
#: a Message record up to its data, as mcap's Message.write lays it out (a tenth of its cost, per message):
#: opcode, record length, channel id, sequence, log time, publish time
_MESSAGE_HEADER = struct.Struct("<BQHIQQ")
_MESSAGE_FIELDS_LENGTH = _MESSAGE_HEADER.size - 9


def _serialize(*records: McapRecord) -> bytes:
    """The bytes of ``records``, one after the other."""
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return builder.end()


class CheckpointingMcapWriter:
    """Writes one MCAP file, keeping it readable (footer and summary in place) after every chunk."""

    def __init__(
        self,
        path: str | Path,
        profile: str = "ros2",
        library: str = LIBRARY,
        chunk_bytes: int = DEFAULT_CHUNK_BYTES,
        chunk_seconds: float = DEFAULT_CHUNK_SECONDS,
        fsync: bool = False,
        overwrite: bool = True,
    ):
        """Create ``path`` (truncating it, or failing with FileExistsError if ``overwrite`` is False)."""
        if chunk_bytes <= 0 or chunk_seconds <= 0:
            raise ValueError(f"chunk_bytes and chunk_seconds must be positive, got {chunk_bytes}, {chunk_seconds}")
        self.path = Path(path)
        self.chunk_bytes = chunk_bytes
        self.chunk_seconds = chunk_seconds
        self._fsync = fsync
        self._compressor = zstandard.ZstdCompressor(level=_ZSTD_LEVEL)
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._in_data_section: set[tuple[int, int]] = set()  # (opcode, id) of schemas/channels already written
        #: channels whose definitions are written, while the writer is open (add_message's checks passed)
        self._defined_channels: set[int] = set()
        self._message_counts: dict[int, int] = {}
        self._message_start_time = 0
        self._message_end_time = 0
        self._chunk_count = 0
        self._chunk_index_records = bytearray()
        self._metadata_index_records = bytearray()
        self._metadata_count = 0
        self._chunk_records = bytearray()
        self._chunk_message_offsets: dict[int, list[tuple[int, int]]] = {}
        self._chunk_start_time = 0
        self._chunk_end_time = 0
        self._chunk_opened_at = 0.0
        self._closed = False
        flags = os.O_RDWR | os.O_CREAT | (os.O_TRUNC if overwrite else os.O_EXCL)
        self._fd = os.open(self.path, flags, 0o644)
        start = MCAP0_MAGIC + _serialize(Header(profile=profile, library=library))
        self._data_end = len(start)
        self._data_crc = zlib.crc32(start)
        self._write_checkpoint(0, start)

    # Registration -----------------------------------------------------------------------

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema; return its id (from 1)."""
        schema_id = len(self._schemas) + 1
        self._schemas[schema_id] = Schema(id=schema_id, name=name, encoding=encoding, data=data)
        return schema_id

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str] | None = None
    ) -> int:
        """Register a channel (``schema_id`` 0: no schema); return its id (from 1)."""
        if schema_id != 0 and schema_id not in self._schemas:
            raise ValueError(f"unknown schema id {schema_id} for channel {topic}")
        channel_id = len(self._channels) + 1
        self._channels[channel_id] = Channel(
            id=channel_id,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata or {}),
        )
        self._message_counts[channel_id] = 0
        return channel_id

    def add_metadata(self, name: str, metadata: dict[str, str]) -> None:
        """Write one Metadata record now (between chunks) and index it in the summary."""
        if self._closed:
            raise ValueError(f"{self.path}: writer is closed")
        record = _serialize(Metadata(name=name, metadata=dict(metadata)))
        offset = self._data_end
        self._metadata_index_records += _serialize(MetadataIndex(offset=offset, length=len(record), name=name))
        self._metadata_count += 1
        self._data_crc = zlib.crc32(record, self._data_crc)
        self._data_end = offset + len(record)
        self._write_checkpoint(offset, record)

    # Messages ---------------------------------------------------------------------------

    def add_message(
        self,
        channel_id: int,
        log_time: int,
        data: bytes,
        publish_time: int | None = None,
        sequence: int | None = None,
    ) -> None:
        """Append one message to the open chunk; flush the chunk if it is full or due.

        ``publish_time`` defaults to ``log_time``; ``sequence`` to a per-channel counter from 1.
        """
        if channel_id not in self._defined_channels:
            if self._closed:
                raise ValueError(f"{self.path}: writer is closed")
            channel = self._channels.get(channel_id)
            if channel is None:
                raise ValueError(f"unknown channel id {channel_id}")
            self._write_definitions_once(channel)
            self._defined_channels.add(channel_id)
        count = self._message_counts[channel_id] + 1
        self._message_counts[channel_id] = count
        records = self._chunk_records
        offsets = self._chunk_message_offsets
        if not offsets:
            self._chunk_opened_at = time.monotonic()
            self._chunk_start_time = self._chunk_end_time = log_time
        elif log_time < self._chunk_start_time:
            self._chunk_start_time = log_time
        elif log_time > self._chunk_end_time:
            self._chunk_end_time = log_time
        entries = offsets.get(channel_id)
        if entries is None:
            entries = offsets[channel_id] = []
        entries.append((log_time, len(records)))
        records += _MESSAGE_HEADER.pack(
            Opcode.MESSAGE,
            _MESSAGE_FIELDS_LENGTH + len(data),
            channel_id,
            count if sequence is None else sequence,
            log_time,
            log_time if publish_time is None else publish_time,
        )
        records += data
        if len(records) > self.chunk_bytes or time.monotonic() - self._chunk_opened_at >= self.chunk_seconds:
            self.flush()

    def flush_if_due(self) -> bool:
        """Flush the open chunk if ``chunk_seconds`` have passed since its first message; True if flushed."""
        if self._chunk_message_offsets and time.monotonic() - self._chunk_opened_at >= self.chunk_seconds:
            return self.flush()
        return False

    def flush(self) -> bool:
        """Write the open chunk and a fresh summary and footer; True if there was a chunk to write."""
        if self._closed or not self._chunk_message_offsets:
            return False
        chunk_start = self._data_end
        uncompressed = bytes(self._chunk_records)
        self._chunk_records = bytearray()
        compressed = self._compressor.compress(uncompressed)
        chunk = Chunk(
            compression="zstd",
            data=compressed,
            message_start_time=self._chunk_start_time,
            message_end_time=self._chunk_end_time,
            uncompressed_crc=zlib.crc32(uncompressed),
            uncompressed_size=len(uncompressed),
        )
        builder = RecordBuilder()
        chunk.write(builder)
        chunk_length = builder.count
        index_offsets: dict[int, int] = {}
        for channel_id, entries in self._chunk_message_offsets.items():
            index_offsets[channel_id] = chunk_start + builder.count
            MessageIndex(channel_id=channel_id, records=sorted(entries)).write(builder)
        block = builder.end()
        self._chunk_index_records += _serialize(
            ChunkIndex(
                message_start_time=chunk.message_start_time,
                message_end_time=chunk.message_end_time,
                chunk_start_offset=chunk_start,
                chunk_length=chunk_length,
                message_index_offsets=index_offsets,
                message_index_length=len(block) - chunk_length,
                compression=chunk.compression,
                compressed_size=len(compressed),
                uncompressed_size=chunk.uncompressed_size,
            )
        )
        if self._chunk_count == 0:
            self._message_start_time, self._message_end_time = chunk.message_start_time, chunk.message_end_time
        else:
            self._message_start_time = min(self._message_start_time, chunk.message_start_time)
            self._message_end_time = max(self._message_end_time, chunk.message_end_time)
        self._chunk_count += 1
        self._data_crc = zlib.crc32(block, self._data_crc)
        self._data_end = chunk_start + len(block)
        self._chunk_message_offsets = {}
        self._write_checkpoint(chunk_start, block)
        return True

    def close(self) -> None:
        """Flush the open chunk and close the file (idempotent)."""
        if self._closed:
            return
        try:
            self.flush()
        finally:
            self._closed = True
            self._defined_channels.clear()  # so that add_message checks again, and refuses
            os.close(self._fd)

    @property
    def message_counts(self) -> dict[int, int]:
        """Messages added so far, by channel id (flushed or still in the open chunk)."""
        return dict(self._message_counts)

    @property
    def chunk_count(self) -> int:
        """Chunks written to the file so far."""
        return self._chunk_count

    def __enter__(self) -> CheckpointingMcapWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self.close()

    # Internals --------------------------------------------------------------------------

    def _write_definitions_once(self, channel: Channel) -> None:
        """Put the channel's schema and the channel into the open chunk the first time they are used."""
        schema = self._schemas.get(channel.schema_id)
        for opcode, record in ((Opcode.SCHEMA, schema), (Opcode.CHANNEL, channel)):
            if record is not None and (opcode, record.id) not in self._in_data_section:
                self._chunk_records += _serialize(record)
                self._in_data_section.add((opcode, record.id))

    def _summary_and_footer(self) -> bytes:
        """DataEnd, summary, summary offsets, Footer and magic for a data section ending at ``_data_end``."""
        data_end_record = _serialize(DataEnd(data_section_crc=self._data_crc))
        summary_start = self._data_end + len(data_end_record)
        statistics = Statistics(
            message_count=sum(self._message_counts.values()),
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=0,
            metadata_count=self._metadata_count,
            chunk_count=self._chunk_count,
            message_start_time=self._message_start_time,
            message_end_time=self._message_end_time,
            channel_message_counts=dict(self._message_counts),
        )
        groups = (
            (Opcode.SCHEMA, _serialize(*self._schemas.values())),
            (Opcode.CHANNEL, _serialize(*self._channels.values())),
            (Opcode.STATISTICS, _serialize(statistics)),
            (Opcode.METADATA_INDEX, bytes(self._metadata_index_records)),
            (Opcode.CHUNK_INDEX, bytes(self._chunk_index_records)),
        )
        summary = bytearray()
        offsets = []
        for opcode, group in groups:
            if group:
                offsets.append(
                    SummaryOffset(
                        group_opcode=opcode, group_start=summary_start + len(summary), group_length=len(group)
                    )
                )
                summary += group
        summary_offset_start = summary_start + len(summary)
        summary += _serialize(*offsets)
        footer_prefix = bytes([Opcode.FOOTER]) + _FOOTER_BODY_LENGTH.to_bytes(8, "little")
        footer_prefix += summary_start.to_bytes(8, "little") + summary_offset_start.to_bytes(8, "little")
        summary_crc = zlib.crc32(footer_prefix, zlib.crc32(summary))
        footer = _serialize(
            Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=summary_crc)
        )
        return data_end_record + bytes(summary) + footer + MCAP0_MAGIC

    def _write_checkpoint(self, offset: int, data_records: bytes) -> None:
        """Write ``data_records`` at ``offset`` followed by a fresh tail, in one call; cut the file there."""
        payload = memoryview(data_records + self._summary_and_footer())
        end = offset + len(payload)
        while payload:
            written = os.pwrite(self._fd, payload, offset)
            payload, offset = payload[written:], offset + written
        os.ftruncate(self._fd, end)
        if self._fsync:
            os.fsync(self._fd)
