"""`sea log recover`: a killed or damaged run's log rebuilt as a finished, indexed file, from
every record that passes its checks (tools.logs.scan): the chunks after a damaged one as well as
those before it, each schema and channel once, under the ids it had."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from .reader import records
from .scan import Damage
from .writer import CHUNK


@dataclass
class Recovered:
    """What went into the new file, and what of the old one could not be read."""
    messages: int = 0
    damage: list[Damage] = field(default_factory=list)


def recover(src: str | Path, dst: str | Path) -> Recovered:
    """Copy every good record of `src` (schemas, channels, messages, metadata, as they are)
    into a finished, indexed `dst`."""
    if Path(dst).exists() and os.path.samefile(src, dst):
        raise ValueError(f"{dst}: the log being recovered; give another output file")
    done = Recovered()
    with open(dst, "wb") as out:
        writer = Writer(out, chunk_size=CHUNK, compression=CompressionType.ZSTD)
        writer.start(profile="", library="shape-compliance (sea log recover)")
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        for record in records(src, damage=done.damage):
            if isinstance(record, Schema):
                if record.id not in schema_ids:
                    schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                                   record.data)
            elif isinstance(record, Channel):
                if record.id not in channel_ids:
                    channel_ids[record.id] = writer.register_channel(
                        record.topic, record.message_encoding,
                        schema_ids.get(record.schema_id, 0), dict(record.metadata))
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(channel_ids[record.channel_id], record.log_time, record.data,
                                   record.publish_time, record.sequence)
                done.messages += 1
        writer.finish()
    return done
