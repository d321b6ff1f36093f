"""An MCAP file's records read fast, in file order and checked, for every reader of a log
(`sea log info`, `plot`, `export`, `candump`, `render`, `serve`, `recover`, the experiments).

The `mcap` library's StreamReader builds an object for every record through a stream object:
every message of every channel, every message index. A minute's log holds some 20 000
messages, and a reader that wants one channel paid about half a second for them all. This
reads the same records from the same bytes with `struct` and slices. Schema, Channel, Metadata
and Header records still go through the mcap library's own classes. Messages come out as plain
(channel id, log time, data) tuples (`full=True`: the mcap library's Message records), and only
those `keep` wants have their data copied. The records no reader here uses are skipped by
their length: message and chunk indexes, statistics. Reading ends at the data section's end:
the summary repeats the schemas and channels, and is read only to find the chunks.

Checks (the MCAP spec, mcap.dev/spec): each chunk's data must decompress to its stated size
and match its CRC32 (`uncompressed_crc`, where the writer gave one); a record must fit in the
file; a finished file's summary must match its CRC (the footer's). A file still being written
or killed ends in a torn record: that is its end, not damage, unless a good chunk follows it.
What fails a check is damage (`Damage`): reading goes on at the next good chunk, found from the
summary's chunk index or, without one, by looking for a chunk that passes every check (with
the summary's copies of the schemas and channels first, where it has them). With a
`damage` list each damaged span is appended to it; without one, the first raises DamagedLog
after every record before it has been yielded.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Header, Message, Metadata, Schema, Statistics

MAGIC = b"\x89MCAP0\r\n"  # an MCAP file starts with it, and a finished one ends with it
RECORD = struct.Struct("<BQ")  # opcode, body length
MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, CRC, compression length
FOOTER = struct.Struct("<QQI")  # summary start, summary offset start, summary CRC
_PARSED = {int(Opcode.SCHEMA): Schema, int(Opcode.CHANNEL): Channel,
           int(Opcode.METADATA): Metadata, int(Opcode.HEADER): Header}
_IN_CHUNK = frozenset((int(Opcode.SCHEMA), int(Opcode.CHANNEL)))
_MESSAGE, _CHUNK, _INDEX = int(Opcode.MESSAGE), int(Opcode.CHUNK), int(Opcode.MESSAGE_INDEX)
_DATA_END, _FOOTER = int(Opcode.DATA_END), int(Opcode.FOOTER)
_READ = frozenset((_MESSAGE, _CHUNK, *_PARSED))
_KNOWN = frozenset(int(o) for o in Opcode)
_SEARCH_BLOCK = 1 << 20  # bytes looked through at once for the next good chunk


class DamagedLog(ValueError):
    """A log with a record that fails its checks (a reader without a `damage` list)."""

    def __init__(self, path: str | Path, damage: Damage):
        self.damage = damage
        super().__init__(f"{path}: damaged at byte {damage.start} ({damage.why}); `sea log info` "
                         "names what is lost, `sea log recover` keeps every good chunk")


@dataclass
class Damage:
    """A span of the file that failed its checks: bytes `start` to `end` (where reading went
    on, or the file's end), the chunks and messages in it where the file says (None where it
    does not), and the log times of the messages around it (ns; None at either end)."""
    start: int
    end: int
    why: str
    chunks: int | None = None
    messages: int | None = None
    after_ns: int | None = None  # the last good message before it
    before_ns: int | None = None  # the first good message after it
    first_ns: int | None = None  # what the lost chunks held, from the summary's chunk index
    last_ns: int | None = None


@dataclass
class _Summary:
    chunks: list[ChunkIndex]
    statistics: Statistics | None
    definitions: list  # its copies of the Schema and Channel records


def _parse(opcode: int, body: bytes):
    return _PARSED[opcode].read(ReadDataStream(io.BytesIO(body)))


def _chunk_data(body: bytes) -> bytes:
    """A chunk record's records, decompressed and checked; ValueError saying what failed."""
    if len(body) < CHUNK_HEAD.size:
        raise ValueError("a chunk shorter than its header")
    size, crc, n = CHUNK_HEAD.unpack_from(body)[2:]
    pos = CHUNK_HEAD.size
    if n > 16 or pos + n + 8 > len(body):
        raise ValueError("a chunk whose header does not read")
    compression = body[pos:pos + n]
    (length,) = struct.unpack_from("<Q", body, pos + n)
    pos += n + 8
    if pos + length != len(body):
        raise ValueError("a chunk whose data length does not match its record")
    data = body[pos:]
    try:
        if compression == b"zstd":
            data = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == b"lz4":
            import lz4.frame
            data = lz4.frame.decompress(data)
        elif compression != b"":
            raise ValueError(f"a chunk compressed with {compression!r}")
    except zstandard.ZstdError as exc:
        raise ValueError(f"a chunk that does not decompress ({exc})") from None
    if len(data) != size:
        raise ValueError(f"a chunk of {len(data)} bytes where its header says {size}")
    if crc and zlib.crc32(data) != crc:
        raise ValueError("a chunk that fails its CRC")
    return data


def _message(full: bool, channel: int, seq: int, log_time: int, pub: int, payload: bytes):
    """A message as the readers take it: the mcap library's record, or a plain tuple."""
    return (Message(channel, log_time, payload, pub, seq) if full
            else (channel, log_time, payload))


def _messages(data: bytes, keep: Callable[[int], bool], full: bool) -> Iterator:
    """The records of a chunk's uncompressed data."""
    pos, end = 0, len(data) - RECORD.size
    while pos <= end:
        opcode, n = RECORD.unpack_from(data, pos)
        pos += RECORD.size
        if opcode == _MESSAGE:
            channel, seq, log_time, pub = MESSAGE.unpack_from(data, pos)
            if keep(channel):
                yield _message(full, channel, seq, log_time, pub,
                               data[pos + MESSAGE.size:pos + n])
        elif opcode in _IN_CHUNK:
            yield _parse(opcode, data[pos:pos + n])
        pos += n


def _read(opcode: int, body: bytes, keep: Callable[[int], bool], full: bool):
    """(what a record yields, the first and last log time it holds or None): a chunk checked
    whole first (tools.logs.scan's checks), its records then read as they are taken."""
    if opcode == _CHUNK:
        data = _chunk_data(body)
        return _messages(data, keep, full), *CHUNK_HEAD.unpack_from(body)[:2]
    if opcode == _MESSAGE:
        channel, seq, t, pub = MESSAGE.unpack_from(body)
        kept = [_message(full, channel, seq, t, pub, body[MESSAGE.size:])] if keep(channel) else []
        return kept, t, t
    return [_parse(opcode, body)], None, None


def _summary(f, size: int) -> _Summary | None:
    """A finished file's chunk index and statistics, if its footer and summary check out."""
    tail = RECORD.size + FOOTER.size + len(MAGIC)
    if size < len(MAGIC) + tail:
        return None
    f.seek(size - tail)
    last = f.read(tail)
    opcode, n = RECORD.unpack_from(last)
    if last[-len(MAGIC):] != MAGIC or opcode != _FOOTER or n != FOOTER.size:
        return None
    start, _, crc = FOOTER.unpack_from(last, RECORD.size)
    if not len(MAGIC) <= start <= size - tail:
        return None
    f.seek(start)
    section = f.read(size - tail - start)
    if crc and zlib.crc32(last[:-len(MAGIC) - 4], zlib.crc32(section)) != crc:
        return None
    chunks, statistics, definitions, pos = [], None, [], 0
    try:
        while pos + RECORD.size <= len(section):
            opcode, n = RECORD.unpack_from(section, pos)
            body = section[pos + RECORD.size:pos + RECORD.size + n]
            if opcode == int(Opcode.CHUNK_INDEX):
                chunks.append(ChunkIndex.read(ReadDataStream(io.BytesIO(body))))
            elif opcode == int(Opcode.STATISTICS):
                statistics = Statistics.read(ReadDataStream(io.BytesIO(body)))
            elif opcode in _IN_CHUNK:
                definitions.append(_parse(opcode, body))
            pos += RECORD.size + n
    except Exception:  # a summary that does not read: as if there were none
        return None
    return _Summary(sorted(chunks, key=lambda c: c.chunk_start_offset), statistics,
                    definitions)


def _is_chunk(f, offset: int, end: int) -> bool:
    """Whether a chunk record that passes every check starts at `offset`."""
    f.seek(offset)
    head = f.read(RECORD.size)
    if len(head) < RECORD.size:
        return False
    opcode, n = RECORD.unpack(head)
    if opcode != _CHUNK or offset + RECORD.size + n > end:
        return False
    try:
        _chunk_data(f.read(n))
    except ValueError:
        return False
    return True


def _next_chunk(f, after: int, end: int, summary: _Summary | None) -> int | None:
    """The offset of the first good chunk that starts after byte `after`, or None."""
    if summary is not None:
        for c in summary.chunks:
            if c.chunk_start_offset > after and _is_chunk(f, c.chunk_start_offset, end):
                return c.chunk_start_offset
        return None
    pos = after + 1
    while pos < end:
        f.seek(pos)
        block = f.read(min(_SEARCH_BLOCK, end - pos))
        i = block.find(b"\x06")
        while i >= 0:
            if _is_chunk(f, pos + i, end):
                return pos + i
            i = block.find(b"\x06", i + 1)
        pos += len(block)
    return None


def _indexed(f, offset: int, end: int) -> int | None:
    """The messages that the message index records at `offset` (after a chunk) list."""
    count, seen = 0, False
    while offset + RECORD.size <= end:
        f.seek(offset)
        opcode, n = RECORD.unpack(f.read(RECORD.size))
        if opcode != _INDEX or offset + RECORD.size + n > end or n < 6:
            break
        (length,) = struct.unpack_from("<I", f.read(6), 2)
        if length % 16 or length + 6 != n:
            break
        count, seen = count + length // 16, True
        offset += RECORD.size + n
    return count if seen else None


def scan(path: str | Path, keep: Callable[[int], bool] = lambda channel: True,
         chunks: bool = True, damage: list[Damage] | None = None,
         full: bool = False) -> Iterator:
    """Schema, Channel, Metadata and Header records (the mcap library's), and each message
    whose channel id `keep` takes as (channel id, log time ns, data bytes), in file order, up
    to the data section's end. `chunks=False` skips the chunks unopened (what lies outside
    them: metadata, the header). Damage: see the module's text."""
    with open(path, "rb") as f:
        if len(f.read(len(MAGIC))) < len(MAGIC):  # tools.logs.reader.checked_log has looked
            return
        end = os.fstat(f.fileno()).st_size
        summary: _Summary | None | bool = False  # read at the first damage (False: not yet)
        pos, last_ns, open_span = len(MAGIC), None, None
        while pos + RECORD.size <= end:
            f.seek(pos)
            opcode, n = RECORD.unpack(f.read(RECORD.size))
            body_at = pos + RECORD.size
            why = None
            if opcode in (_DATA_END, _FOOTER):
                break
            if opcode not in _KNOWN and opcode < 0x80:  # 0x80 and up: private records
                why = f"an unknown record (opcode {opcode:#x})"
            elif body_at + n > end:
                why = "a record that runs past the file's end"
            elif opcode not in _READ or opcode == _CHUNK and not chunks:
                pos = body_at + n
                continue
            if why is None:
                try:
                    items, first, last = _read(opcode, f.read(n), keep, full)
                    yield from items  # a chunk's lazily: its channels come before its messages
                    if first is not None:
                        last_ns = last
                        if open_span is not None:
                            open_span.before_ns, open_span = first, None
                except Exception as exc:
                    why = str(exc) if isinstance(exc, ValueError) and opcode == _CHUNK \
                        else f"a record (opcode {opcode:#x}) that does not read"
            if why is None:
                pos = body_at + n
                continue
            if summary is False:
                summary = _summary(f, end)
            resume = _next_chunk(f, pos, end, summary)
            torn = why.startswith("a record that runs past") and summary is None
            if resume is None and torn:
                return  # the torn tail of a file still being written or killed
            span = _span(f, pos, resume if resume is not None else end, end, why, opcode,
                         n, summary, last_ns)
            if damage is None:
                raise DamagedLog(path, span)
            damage.append(span)
            open_span = span
            if resume is None:
                return
            if summary is not None:  # the schemas and channels the damage may have held
                yield from summary.definitions
            pos = resume


def _span(f, start: int, stop: int, end: int, why: str, opcode: int, n: int,
          summary: _Summary | None, last_ns: int | None) -> Damage:
    """What a damaged span holds: its chunks and messages where the file says."""
    span = Damage(start, stop, why, after_ns=last_ns)
    if summary is not None:
        lost = [c for c in summary.chunks if start <= c.chunk_start_offset < stop]
        span.chunks = len(lost)
        if lost:
            span.first_ns = min(c.message_start_time for c in lost)
            span.last_ns = max(c.message_end_time for c in lost)
        counts = [_indexed(f, c.chunk_start_offset + c.chunk_length, end) for c in lost]
        span.messages = None if None in counts else sum(counts)
    elif opcode == _CHUNK and start + RECORD.size + n <= stop:
        span.chunks = 1 if _next_chunk_header(f, start, n, stop) else None
        span.messages = _indexed(f, start + RECORD.size + n, stop) if span.chunks else None
    return span


def _next_chunk_header(f, start: int, n: int, stop: int) -> bool:
    """Whether the damaged chunk at `start` is followed by its message indexes or by `stop`:
    then it was one chunk, its length intact."""
    after = start + RECORD.size + n
    if after == stop:
        return True
    f.seek(after)
    head = f.read(RECORD.size)
    return len(head) == RECORD.size and RECORD.unpack(head)[0] == _INDEX


def count_messages(path: str | Path) -> int | None:
    """The messages a finished file's summary says it holds (its statistics), or None."""
    with open(path, "rb") as f:
        summary = _summary(f, os.fstat(f.fileno()).st_size)
    if summary is None or summary.statistics is None:
        return None
    return summary.statistics.message_count
