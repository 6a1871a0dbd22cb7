"""The records inside an MCAP file's blocks (no ROS import): a chunk's content decompressed and checked, and
its messages found by reading the records one by one or, for chosen channels, through the chunk's index."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Container
from dataclasses import dataclass
from io import BytesIO

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Schema

try:
    import lz4.frame as lz4_frame
except ImportError:  # lz4 chunks are then refused by name
    lz4_frame = None

RECORD_HEAD = struct.Struct("<BQ")  # opcode, body length
MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression name length
MESSAGE_INDEX_HEAD = struct.Struct("<HI")  # channel id, byte length of the (time, offset) pairs
TIME_OFFSET = struct.Struct("<QQ")


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    message_encoding: str
    schema_id: int
    metadata: dict[str, str]


class UnreadableBlockError(Exception):
    pass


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
            raise UnreadableBlockError("lz4 chunk, but the lz4 package is not installed")
        if complete:
            return lz4_frame.decompress(data)
        try:
            return lz4_frame.LZ4FrameDecompressor().decompress(data)
        except RuntimeError:
            return b""
    raise UnreadableBlockError(f"unsupported chunk compression {compression!r}")


def chunk_content(body: bytes, complete: bool) -> tuple[int, int, bytes]:
    """(message start time, end time, records) of a Chunk record's body; UnreadableBlockError if unreadable."""
    if len(body) < CHUNK_HEAD.size:
        return 0, 0, b""
    start, end, size, crc, name_length = CHUNK_HEAD.unpack_from(body)
    data_at = CHUNK_HEAD.size + name_length + 8
    if len(body) < data_at:
        return start, end, b""
    compression = body[CHUNK_HEAD.size : data_at - 8].decode("utf-8", errors="replace")
    (data_length,) = struct.unpack_from("<Q", body, data_at - 8)
    data = body[data_at : data_at + data_length]
    if complete and len(data) != data_length:
        raise UnreadableBlockError(f"chunk data is {len(data)} bytes, its header says {data_length}")
    try:
        records = _decompress(compression, data, size, complete)
    except (zstandard.ZstdError, RuntimeError) as error:
        raise UnreadableBlockError(f"chunk does not decompress: {error}") from None
    if complete and crc != 0 and zlib.crc32(records) != crc:
        raise UnreadableBlockError("chunk CRC mismatch")
    return start, end, records


def parse_records(
    buffer: bytes,
    schemas: dict[int, Schema],
    channels: dict[int, ChannelInfo],
    channel_ids: Container[int] | None = None,
) -> list[tuple[int, int, int, bytes]]:
    """The messages (log time, publish time, channel id, data) among the complete records of ``buffer``
    (of the channels ``channel_ids`` only, if given).

    Schema and Channel records met on the way are added to ``schemas`` and ``channels``.
    """
    messages = []
    position, end = 0, len(buffer)
    while position + RECORD_HEAD.size <= end:
        opcode, length = RECORD_HEAD.unpack_from(buffer, position)
        body_at = position + RECORD_HEAD.size
        position = body_at + length
        if position > end:
            break
        if opcode == Opcode.MESSAGE and length >= MESSAGE_HEAD.size:
            channel_id, _, log_time, publish_time = MESSAGE_HEAD.unpack_from(buffer, body_at)
            if channel_ids is not None and channel_id not in channel_ids:
                continue
            messages.append((log_time, publish_time, channel_id, buffer[body_at + MESSAGE_HEAD.size : position]))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            stream = ReadDataStream(BytesIO(buffer[body_at:position]))
            try:
                record = Schema.read(stream) if opcode == Opcode.SCHEMA else Channel.read(stream)
            except (McapError, struct.error, UnicodeDecodeError) as error:
                raise UnreadableBlockError(f"a {Opcode(opcode).name.lower()} record does not parse: {error}") from None
            if isinstance(record, Schema):
                schemas.setdefault(record.id, record)
            else:
                channels.setdefault(
                    record.id, ChannelInfo(record.topic, record.message_encoding, record.schema_id, record.metadata)
                )
    return messages


def indexed_messages(
    records: bytes, offsets: list[int] | None, channel_ids: Container[int]
) -> list[tuple[int, int, int, bytes]] | None:
    """The messages (as ``parse_records`` gives them) at ``offsets`` of a chunk's records; None if an
    offset is not a message of ``channel_ids`` (then the records are read one by one)."""
    if offsets is None:
        return None
    messages = []
    end = len(records)
    for offset in offsets:
        if offset + RECORD_HEAD.size + MESSAGE_HEAD.size > end:
            return None
        opcode, length = RECORD_HEAD.unpack_from(records, offset)
        body_at = offset + RECORD_HEAD.size
        if opcode != Opcode.MESSAGE or length < MESSAGE_HEAD.size or body_at + length > end:
            return None
        channel_id, _, log_time, publish_time = MESSAGE_HEAD.unpack_from(records, body_at)
        if channel_id not in channel_ids:
            return None
        messages.append((log_time, publish_time, channel_id, records[body_at + MESSAGE_HEAD.size : body_at + length]))
    return messages
