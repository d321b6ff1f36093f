"""An MCAP file's records read fast and in file order, for the log's readers (`sea log plot`,
`info`, `export`, the experiments).

The `mcap` library's StreamReader builds an object for every record through a stream object:
every message of every channel, every message index. A minute's log holds some 20 000
messages, and a reader that wants one channel paid about half a second for them all. This
reads the same records from the same bytes with `struct` and slices. Schema, Channel, Metadata
and Header records still go through the mcap library's own classes. Messages come out as plain
(channel id, log time, data) tuples, and only those `keep` wants have their data copied. The
records no reader here uses are skipped by their length: message and chunk indexes,
statistics, the summary.

Like `tools.mcaplog.records`, it reads a file still being written or never finished (no
summary), and stops quietly at the first record that is incomplete or will not decompress.
The MCAP format (mcap.dev/spec): the magic, then records of an opcode (u8), a length (u64 LE)
and a body; a Chunk holds Schema, Channel and Message records, compressed.
"""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Callable, Iterator
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Header, Metadata, Schema
from mcap.stream_reader import get_chunk_data_stream

RECORD = struct.Struct("<BQ")  # opcode, body length
MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_PARSED = {int(Opcode.SCHEMA): Schema, int(Opcode.CHANNEL): Channel,
           int(Opcode.METADATA): Metadata, int(Opcode.HEADER): Header}
_IN_CHUNK = frozenset((int(Opcode.SCHEMA), int(Opcode.CHANNEL)))
_MESSAGE, _CHUNK, _FOOTER = int(Opcode.MESSAGE), int(Opcode.CHUNK), int(Opcode.FOOTER)
_READ = frozenset((_MESSAGE, _CHUNK, *_PARSED))


def _parse(opcode: int, body: bytes):
    return _PARSED[opcode].read(ReadDataStream(io.BytesIO(body)))


def _messages(data: bytes, keep: Callable[[int], bool]) -> Iterator:
    """The records of a chunk's uncompressed data."""
    pos, end = 0, len(data) - RECORD.size
    while pos <= end:
        opcode, n = RECORD.unpack_from(data, pos)
        pos += RECORD.size
        if opcode == _MESSAGE:
            channel, _, log_time, _ = MESSAGE.unpack_from(data, pos)
            if keep(channel):
                yield channel, log_time, data[pos + MESSAGE.size:pos + n]
        elif opcode in _IN_CHUNK:
            yield _parse(opcode, data[pos:pos + n])
        pos += n


def scan(path: str | Path, keep: Callable[[int], bool] = lambda channel: True,
         chunks: bool = True) -> Iterator:
    """Schema, Channel, Metadata and Header records (the mcap library's), and each message
    whose channel id `keep` takes as (channel id, log time ns, data bytes), in file order.
    `chunks=False` skips the chunks unopened (what lies outside them: metadata, the header)."""
    with open(path, "rb") as f:
        if len(f.read(8)) < 8:  # the magic: tools.mcaplog.checked_log has looked at it
            return
        end = os.fstat(f.fileno()).st_size  # a record beyond it is torn (or garbage)
        while True:
            head = f.read(RECORD.size)
            if len(head) < RECORD.size:
                return
            opcode, n = RECORD.unpack(head)
            if opcode == _FOOTER or f.tell() + n > end:
                return
            if opcode not in _READ or opcode == _CHUNK and not chunks:
                f.seek(n, io.SEEK_CUR)
                continue
            body = f.read(n)
            try:
                if opcode == _CHUNK:
                    stream, length = get_chunk_data_stream(Chunk.read(ReadDataStream(
                        io.BytesIO(body))))
                    yield from _messages(stream.read(length), keep)
                elif opcode == _MESSAGE:
                    channel, _, log_time, _ = MESSAGE.unpack_from(body)
                    if keep(channel):
                        yield channel, log_time, body[MESSAGE.size:]
                else:
                    yield _parse(opcode, body)
            except Exception:  # a record that will not read or decompress: the end
                return
