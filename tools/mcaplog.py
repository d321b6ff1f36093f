"""MCAP run logs (docs/daemon.md, "Logs"): JSON-schema channels Foxglove plots without
extensions (the channels and the encoding: `tools.logfile`).

Writing stays off the control loop's core. `McapLog.write` keeps each message (topic, time,
dict) as it is and hands them over in batches (64 messages or 50 ms, whichever comes first),
pickled, to a writer process (`tools.logwriter`) that encodes the JSON and writes the file.
The pipe holds about a megabyte: when the writer falls that far behind (a lockstep run outpaces
it, or the disk stalls), `write` waits for it rather than drop a message or let memory grow. A
writer that died is an error at the next hand-over, not a hang. `process=False` writes in the
caller's thread instead (`recover`, and where a process cannot be started).

Kills: the file is written in chunks of 32 KiB (zstd), and a completed chunk is flushed to disk.
A killed daemon leaves the writer to finish the file, less the batch not yet handed over; if the
writer is killed too, `recover` rebuilds a finished, indexed file from every complete chunk.
`read_messages` reads a file's records linearly, which also works on a file that is still being
written or was never finished (with mcap 1.6, `get_summary()` fails on those, and mcap's
NonSeekingReader sorts, so it reads the whole file before it yields anything).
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

from mcap.records import Channel, Header, Message, Metadata
from mcap.stream_reader import StreamReader

from .logfile import CHUNK, SCHEMAS, LogFile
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


class McapLog:
    """A run log being written. `write` is cheap; `close` finishes the file and raises if the
    writer failed."""

    def __init__(self, path: str | Path, metadata: dict[str, dict[str, str]] | None = None,
                 process: bool = True):
        self.path = Path(path)
        self.written = 0
        self._batch: list = []
        self._batch_start = 0.0
        self._proc = None
        self._ready = False
        self._inline = None if process else LogFile(self.path, metadata)
        if process:
            # the writer's imports (about 0.1 s) overlap the daemon's discovery: its "ready"
            # is read at the first hand-over
            self._proc = subprocess.Popen([sys.executable, "-m", "tools.logwriter"],
                                          stdin=subprocess.PIPE, stdout=subprocess.PIPE)
            try:
                fcntl.fcntl(self._proc.stdin.fileno(), fcntl.F_SETPIPE_SZ, PIPE_BYTES)
            except (AttributeError, OSError):
                pass  # not Linux, or above /proc/sys/fs/pipe-max-size: the default 64 KiB
            meta = {name: {k: str(v) for k, v in data.items()}
                    for name, data in (metadata or {}).items()}
            self._send(pickle.dumps((str(self.path), meta)))

    def write(self, topic: str, t: float, message) -> None:
        """Queue one message at time t (s, the run's clock): a dict, or for /can a list of
        (time s, arbitration id, data bytes), which the writer turns into JSON."""
        if topic not in SCHEMAS:
            raise ValueError(f"no channel {topic!r}; channels: {', '.join(SCHEMAS)}")
        self._put((topic, t, message))

    def add_metadata(self, name: str, data: dict) -> None:
        """Queue a metadata record (MCAP allows them anywhere; `read_metadata` keeps the last
        of a name)."""
        self._put((None, name, {k: str(v) for k, v in data.items()}))

    def _put(self, item) -> None:
        if self._inline is not None:
            self._inline.write(item)
            self._inline.flush_chunks()
            self.written += item[0] is not None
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
        self.written += sum(1 for item in batch if item[0] is not None)
        if not self._ready:
            self._ready = "ready" in self._answer()

    def _send(self, payload: bytes) -> None:
        try:
            self._proc.stdin.write(LENGTH.pack(len(payload)) + payload)
            self._proc.stdin.flush()
        except (BrokenPipeError, ValueError):
            self._failed()

    def _answer(self) -> dict:
        """The writer's next answer; a writer that died, failed or went silent is an error."""
        # (Windows' select takes sockets only: there the read just blocks)
        if os.name != "nt" and not select.select([self._proc.stdout], [], [], ANSWER_WITHIN)[0]:
            self._proc.kill()
            self._failed(f"the log writer did not answer within {ANSWER_WITHIN:g} s")
        try:
            answer = pickle.load(self._proc.stdout)
        except (EOFError, pickle.UnpicklingError):
            answer = {}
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
        raise RuntimeError(f"writing {self.path} failed: "
                           f"{why or f'the log writer exited with {code}'}")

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


def _records(path: str | Path):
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


def check_readable(path: str | Path) -> None:
    """ValueError unless `path` is an MCAP file whose first record (its header) reads: a file
    that is the magic followed by garbage is not a log, finished or not."""
    first = next(_records(path), None)
    if not isinstance(first, Header):
        raise ValueError(f"{path}: not a readable MCAP log (nothing after its magic can be read)")


def read_messages(path: str | Path) -> Iterator[tuple[str, float, dict]]:
    """(topic, time s, message) of every readable message, in file order; works on a file that
    is still being written or was killed (up to its last complete chunk)."""
    topics: dict[int, str] = {}
    for record in _records(path):
        if isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Message) and record.channel_id in topics:
            yield topics[record.channel_id], record.log_time / 1e9, json.loads(record.data)


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    return {r.name: dict(r.metadata) for r in _records(path) if isinstance(r, Metadata)}


def is_finished(path: str | Path) -> bool:
    """A finished file ends with the MCAP magic after its footer."""
    data = Path(path).read_bytes()
    return len(data) > 16 and data.endswith(b"\x89MCAP0\r\n")


def recover(src: str | Path, dst: str | Path) -> int:
    """Rewrite every readable message (and the metadata) of `src` into a finished `dst`;
    returns the number of messages."""
    log = McapLog(dst, read_metadata(src), process=False)
    count = 0
    for topic, t, message in read_messages(src):
        if topic in SCHEMAS:
            log.write(topic, t, message)
            count += 1
    log.close()
    return count
