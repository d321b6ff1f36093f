"""MCAP run logs (docs/daemon.md, "Logs") and their live view: the channels, the encoding and
the writing are `tools.logfile`'s (foxglove-sdk); this module hands them over and reads them.

Writing stays off the control loop's core. `McapLog.write` keeps each message (topic, time,
dict) as it is and hands them over in batches (64 messages or 50 ms, whichever comes first),
pickled, to a writer process (`tools.logwriter`) that encodes them, writes the file and serves
the live view (`live=(host, port)`). The pipe holds about a megabyte: when the writer falls
that far behind (a lockstep run outpaces it, or the disk stalls), `write` waits for it rather
than drop a message or let memory grow. A writer that died is an error at the next hand-over,
not a hang. `process=False` writes in the caller's thread instead.

Kills: the file is written in chunks (zstd), each on disk as it completes. A killed daemon
leaves the writer to finish the file, less the batch not yet handed over; if the writer is
killed too, `recover` rebuilds a finished, indexed file from every complete chunk (with the
`mcap` library, record for record). `read_messages` reads a file's records linearly, which
also works on a file that is still being written or was never finished (with mcap 1.6,
`get_summary()` fails on those, and mcap's NonSeekingReader sorts, so it reads the whole file
before it yields anything); it does so with `tools.mcapscan`, which parses only the messages
asked for.
"""

from __future__ import annotations

import json
import os
import pickle
import select
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import orjson
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .logfile import CHUNK, CLOCK, SCENERY, SCHEMAS, LogFile
from .mcapscan import scan
from .logwriter import LENGTH

try:
    import fcntl
except ImportError:  # Windows: no pipe sizing, the default buffer
    fcntl = None

__all__ = ["CHUNK", "SCHEMAS", "McapLog", "check_readable", "is_finished", "read_messages",
           "read_metadata", "recover"]

BATCH = 64  # messages handed to the writer at once
BATCH_AGE = 0.05  # s: or when the oldest waiting is this old (a realtime run's data on disk)
PIPE_BYTES = 1 << 20  # the pipe's buffer (Linux): seconds of a 500 Hz run's log
ANSWER_WITHIN = 60.0  # s: the writer opens the file, or finishes it, within this
MAGIC = b"\x89MCAP0\r\n"  # an MCAP file starts with it, and a finished one ends with it


class McapLog:
    """A run log being written. `write` is cheap; `close` finishes the file and raises if the
    writer failed. `background`: the writer process takes only the cores' idle time (a
    lockstep run's log; tools.logwriter says why), unless SEA_LOG_BACKGROUND=0 is set."""

    def __init__(self, path: str | Path | None, metadata: dict[str, dict[str, str]] | None = None,
                 process: bool = True, live: tuple[str, int] | None = None,
                 can_frames: bool = False, command_socket: str | None = None,
                 background: bool = False):
        self.path = Path(path) if path is not None else None
        self.written = 0
        self.live_port: int | None = None
        self._batch: list = []
        self._batch_start = 0.0
        self._proc = None
        self._ready = False
        self.background = background and os.environ.get("SEA_LOG_BACKGROUND", "1") != "0"
        options = {"can_frames": can_frames, "command_socket": command_socket}
        self._inline = None if process else LogFile(self.path, metadata, live, **options)
        if not process:
            self.live_port = self._inline.port
        if process:
            # the writer's imports (about 0.1 s) overlap the daemon's discovery: its "ready"
            # is read at the first hand-over after it came, or at close (flush)
            # background: a lockstep run's writer takes the cores' idle time (tools.logwriter)
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "tools.logwriter", *["--background"] * self.background],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE)
            try:
                fcntl.fcntl(self._proc.stdin.fileno(), fcntl.F_SETPIPE_SZ, PIPE_BYTES)
            except (AttributeError, OSError):
                pass  # not Linux, or above /proc/sys/fs/pipe-max-size: the default 64 KiB
            meta = {name: {k: str(v) for k, v in data.items()}
                    for name, data in (metadata or {}).items()}
            self._send(pickle.dumps((str(self.path) if self.path else None, meta, live,
                                     options)))
            if live is not None:  # the port is wanted now (the daemon prints the address)
                self._ready = True
                self.live_port = self._answer().get("port")

    def write(self, topic: str, t: float, message) -> None:
        """Queue one message at time t (s, the run's clock): a dict, or for /can a list of
        (time s, arbitration id, data bytes), which the writer turns into JSON."""
        if topic not in SCHEMAS:
            raise ValueError(f"no channel {topic!r}; channels: {', '.join(SCHEMAS)}")
        self._put((topic, t, message))

    def start_clock(self, start_ns: int | None = None) -> None:
        """The run's clock (every message's t) starts now, or at `start_ns` (wall clock):
        the log's times count from it. Before the first message, or it counts from the
        log's opening."""
        self._put((CLOCK, time.time_ns() if start_ns is None else int(start_ns), None))

    def add_scenery(self, scenery: dict, peak_torque: float) -> None:
        """The world's solids (sim.solids.Scenery.as_dict()): `/world` messages that carry
        their poses ("poses") then draw `/scene`, `/tf` and `/com` too."""
        self._put((SCENERY, float(peak_torque), scenery))

    def add_metadata(self, name: str, data: dict) -> None:
        """Queue a metadata record (MCAP allows them anywhere; `read_metadata` keeps the last
        of a name)."""
        self._put((None, name, {k: str(v) for k, v in data.items()}))

    def _put(self, item) -> None:
        if self._inline is not None:
            self._inline.write(item)
            self.written += item[0] in SCHEMAS
            return
        batch = self._batch
        if not batch:
            self._batch_start = time.perf_counter()
        batch.append(item)
        if len(batch) >= BATCH or time.perf_counter() - self._batch_start >= BATCH_AGE:
            self.flush()

    def flush(self) -> None:
        """Hand what is waiting to the writer now."""
        if self._proc is None or not self._batch:
            return
        batch, self._batch = self._batch, []
        self._send(pickle.dumps(batch, protocol=pickle.HIGHEST_PROTOCOL))
        self.written += sum(1 for item in batch if item[0] in SCHEMAS)
        if not self._ready and self._answered():
            self.wait_ready()

    def wait_ready(self) -> None:
        """Wait until the writer has opened the file and set its priority (raises what it
        failed with). Hand-overs do not wait for it."""
        if self._proc is not None and not self._ready:
            self._ready = "ready" in self._answer()

    def _answered(self) -> bool:
        """Whether the writer's answer is there to read now. A realtime loop's first hand-over
        comes while the writer may still be importing (about 0.1 s): it is not waited for, as
        that would stall the loop past the modules' watchdog; a later hand-over or `close`
        reads it. (Windows' select takes no pipes: there it is waited for.)"""
        return os.name == "nt" or bool(select.select([self._proc.stdout], [], [], 0)[0])

    def _send(self, payload: bytes) -> None:
        try:
            self._proc.stdin.write(LENGTH.pack(len(payload)) + payload)
            self._proc.stdin.flush()
        except (BrokenPipeError, ValueError):
            self._failed()

    def _answer(self) -> dict:
        """The writer's next answer; a writer that died, failed or went silent is an error.
        A background writer that has not answered but is still at work (its CPU time grows:
        other load on the machine leaves it little) is waited for."""
        # (Windows' select takes sockets only: there the read just blocks)
        worked = _cpu_time(self._proc.pid) if self.background else None
        while os.name != "nt" and not select.select([self._proc.stdout], [], [],
                                                    ANSWER_WITHIN)[0]:
            before, worked = worked, _cpu_time(self._proc.pid)
            if not (self.background and self._proc.poll() is None and before is not None
                    and worked is not None and worked > before):
                self._proc.kill()
                self._failed(f"the log writer did not answer within {ANSWER_WITHIN:g} s")
        try:
            answer = pickle.load(self._proc.stdout)
        except (EOFError, pickle.UnpicklingError):
            answer = {}
        if answer.get("errno") is not None:  # could not open the file or the live view
            self._proc.wait()
            raise OSError(answer["errno"], answer["error"], answer.get("filename"))
        if "error" in answer or not answer:
            self._failed(answer.get("error"))
        return answer

    def _failed(self, why: str | None = None) -> None:
        if why is None and not self._proc.stdout.closed:
            try:  # what it said before it went, if anything
                why = pickle.load(self._proc.stdout).get("error")
            except Exception:
                why = None
        code = self._proc.wait()
        what = f"writing {self.path}" if self.path else "the live view"
        raise RuntimeError(f"{what} failed: {why or f'the log writer exited with {code}'}")

    def close(self) -> None:
        """Write what is queued, the summary and the footer."""
        if self._inline is not None:
            self._inline.finish()
            return
        if self._proc.stdin.closed:
            return
        self.flush()
        self._send(b"")  # the end
        self._proc.stdin.close()
        if not self._ready:
            self._answer()
        self._answer()  # {"written": N}
        self._proc.wait()


def _cpu_time(pid: int) -> int | None:
    """A process's CPU time so far, in clock ticks (Linux's /proc); None where unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
        return int(fields[11]) + int(fields[12])  # utime, stime (fields 14 and 15)
    except (OSError, IndexError, ValueError):
        return None


def records(path: str | Path):
    """Every complete record of the file, in file order (chunks opened), stopping quietly at
    the first incomplete one of an unfinished file."""
    with open(path, "rb") as f:
        it = iter(StreamReader(f, skip_magic=False).records)
        while True:
            try:
                yield next(it)
            except StopIteration:
                return
            except Exception:  # EndOfFile or a torn record: the file ends here
                return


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
    first = next(records(path), None)
    if not isinstance(first, Header):
        raise ValueError(f"{path}: not a readable MCAP log (nothing after its magic can be read)")


def read_messages(path: str | Path, topics: set[str] | None = None,
                  decode: set[str] | None = None) -> Iterator[tuple[str, float, dict | None]]:
    """(topic, time s of the run, message) of every readable message (of `topics`, if given),
    in file order; works on a file that is still being written or was killed (up to its last
    complete chunk). JSON messages come back as written; Foxglove's protobuf ones as dicts of
    their fields (protobuf's JSON mapping, field names as in the .proto). Times count from the
    run's start (the "time" metadata record; 0 in a log written before it had one). With
    `decode`, only those topics' messages are decoded; the others come as None (counting)."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    wanted: set[int] = set()  # the channels of `topics` (or all), as they appear
    from .protodecode import Decoder  # protobuf's descriptors: for readers only (30 ms)
    decoder = Decoder()
    start_ns = 0
    for record in scan(path, wanted.__contains__):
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
    and reads orjson's own output exactly (tools.logfile.encode writes with it). But it turns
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


def recover(src: str | Path, dst: str | Path) -> int:
    """Copy every readable record of `src` (schemas, channels, messages, metadata, as they
    are) into a finished, indexed `dst`; returns the number of messages."""
    count = 0
    with open(dst, "wb") as out:
        writer = Writer(out, chunk_size=CHUNK, compression=CompressionType.ZSTD)
        writer.start(profile="", library="shape-compliance (sea log recover)")
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        for record in records(src):
            if isinstance(record, Schema):
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                               record.data)
            elif isinstance(record, Channel):
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0),
                    dict(record.metadata))
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(channel_ids[record.channel_id], record.log_time, record.data,
                                   record.publish_time, record.sequence)
                count += 1
        writer.finish()
    return count
