"""A run's log read back (docs/daemon.md, "Logs"): its records in file order, its messages
decoded, its metadata, and whether it was finished. Reads a file that is still being written
or was never finished (with mcap 1.6, `get_summary()` fails on those, and mcap's
NonSeekingReader sorts, so it reads the whole file before it yields anything): `read_messages`
goes through `tools.logs.scan`, which parses only the messages asked for."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path

import orjson
from mcap.records import Channel, Header, Metadata, Schema

from .scan import MAGIC, Damage, DamagedLog, scan  # noqa: F401 (DamagedLog: the readers' error)


def records(path: str | Path, damage: list[Damage] | None = None) -> Iterator:
    """Every record a reader wants (Header, Schema, Channel, Metadata and Message, the mcap
    library's), in file order, checked (tools.logs.scan): a torn tail ends it quietly; damage
    goes to `damage`, or raises DamagedLog without it."""
    return scan(path, damage=damage, full=True)


def checked_log(path: str | Path) -> Path:
    """The log at `path`, or a ValueError saying why it is not one."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{path}: a folder, not a log (give one .mcap file)")
    if not p.is_file():
        raise ValueError(f"{path}: no such file")
    with open(p, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise ValueError(f"{path}: not an MCAP file")
    check_readable(p)
    return p


def check_readable(path: str | Path) -> None:
    """ValueError unless `path` is an MCAP file whose first record (its header) reads: a file
    that is the magic followed by garbage is not a log, finished or not."""
    first = next(scan(path, chunks=False, damage=[]), None)
    if not isinstance(first, Header):
        raise ValueError(f"{path}: not a readable MCAP log (nothing after its magic can be read)")


def check_whole(path: str | Path) -> None:
    """DamagedLog at the first damage of the file (every chunk decompressed and checked, no
    message decoded): for a reader that should not start on a file it cannot finish."""
    for _ in scan(path, lambda channel: False):
        pass


def read_messages(path: str | Path, topics: set[str] | None = None,
                  decode: set[str] | None = None,
                  damage: list[Damage] | None = None) -> Iterator[tuple[str, float, dict | None]]:
    """(topic, time s of the run, message) of every readable message (of `topics`, if given),
    in file order; works on a file that is still being written or was killed (up to its last
    complete chunk). JSON messages come back as written; Foxglove's protobuf ones as dicts of
    their fields (protobuf's JSON mapping, field names as in the .proto). Times count from the
    run's start (the "time" metadata record; 0 in a log written before it had one). With
    `decode`, only those topics' messages are decoded; the others come as None (counting).
    Damage (tools.logs.scan): each span goes to `damage`, and reading goes on past it; without
    it, the first raises DamagedLog."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    wanted: set[int] = set()  # the channels of `topics` (or all), as they appear
    from .protobuf import Decoder  # protobuf's descriptors: for readers only (30 ms)
    decoder = Decoder()
    start_ns = 0
    for record in scan(path, wanted.__contains__, damage=damage):
        if type(record) is tuple:
            cid, log_time, data = record
            channel = channels[cid]
            t = (log_time - start_ns) / 1e9
            if decode is not None and channel.topic not in decode:
                yield channel.topic, t, None
            elif channel.message_encoding == "json":
                yield channel.topic, t, _json(data)
            else:
                yield channel.topic, t, decoder.decode(schemas.get(channel.schema_id),
                                                       channel.message_encoding, data)
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
            if topics is None or record.topic in topics:
                wanted.add(record.id)
        elif isinstance(record, Metadata) and record.name == "time":
            start_ns = int(record.metadata.get("start_ns", 0))


def _json(data: bytes):
    """A JSON message, read back to what was written. orjson is five times as fast as `json`,
    and reads orjson's own output exactly (tools.logs.writer.encode writes with it). But it turns
    integers beyond 64 bits into floats, and refuses NaN and infinities; encode left those
    messages to `json.dumps`, whose separators (", " and ": ") orjson never writes outside a
    string, so a message that has them is read by `json` (a string that has them just takes
    the slower way)."""
    if b": " in data or b", " in data:
        return json.loads(data)
    return orjson.loads(data)


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """Every metadata record's, by name (the last of a name); the chunks stay unopened."""
    return {r.name: dict(r.metadata) for r in scan(path, chunks=False)
            if isinstance(r, Metadata)}


def is_finished(path: str | Path) -> bool:
    """A finished file ends with the MCAP magic after its footer."""
    with open(path, "rb") as f:
        size = f.seek(0, os.SEEK_END)
        if size <= 2 * len(MAGIC):
            return False
        f.seek(size - len(MAGIC))
        return f.read() == MAGIC
