"""Making test bags from recorded ones: a copy with some topics, other Metadata, or extra messages."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer


def copy_bag(
    source: Path,
    target: Path,
    keep: Callable[[str], bool] = lambda topic: True,
    keep_metadata: bool = False,
    metadata: Sequence[tuple[str, dict[str, str]]] = (),
    extra: Sequence[tuple[str, int, bytes]] = (),
) -> Path:
    """A new MCAP file with the kept topics (schemas, channels, times as recorded) in log-time order, the
    ``extra`` (topic, log time, CDR bytes) merged in by time, and the source's Metadata records (if
    ``keep_metadata``) followed by ``metadata`` (name, key-value strings)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with source.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        records = [(record.name, record.metadata) for record in reader.iter_metadata()] if keep_metadata else []
        messages = [(channel.topic, message) for _, channel, message in reader.iter_messages(log_time_order=True)]
    pending = sorted(extra, key=lambda item: item[1])
    with target.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test bag copy")
        schema_ids = {
            schema.id: writer.register_schema(schema.name, schema.encoding, schema.data)
            for schema in summary.schemas.values()
        }
        channel_ids = {
            channel.topic: writer.register_channel(
                channel.topic, channel.message_encoding, schema_ids[channel.schema_id], channel.metadata
            )
            for channel in summary.channels.values()
            if keep(channel.topic)
        }
        for name, data in [*records, *metadata]:
            writer.add_metadata(name, data)
        for topic, message in messages:
            while pending and pending[0][1] <= message.log_time:
                extra_topic, log_time, data = pending.pop(0)
                writer.add_message(channel_ids[extra_topic], log_time, data, log_time)
            if topic in channel_ids:
                writer.add_message(
                    channel_ids[topic], message.log_time, message.data, message.publish_time, message.sequence
                )
        writer.finish()
    return target
