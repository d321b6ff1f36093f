"""The daemon's run log (docs/daemon.md, "Logs") and its live view: the channels, the encoding
and the writing are `tools.logs.writer`'s (foxglove-sdk); this module hands them over.

Writing stays off the control loop's core. `McapLog.write` keeps each message (topic, time,
dict) as it is and hands them over in batches (64 messages or 50 ms, whichever comes first),
pickled, to a writer process (`tools.logs.writer_process`) that encodes them, writes the file
and serves the live view (`live=(host, port)`). The pipe holds about a megabyte: when the
writer falls that far behind (a lockstep run outpaces it, or the disk stalls), `write` waits
for it rather than drop a message or let memory grow. A writer that died is an error at the
next hand-over, not a hang. `process=False` writes in the caller's thread instead.

Kills: the file is written in chunks (zstd), each on disk as it completes. A killed daemon
leaves the writer to finish the file, less the batch not yet handed over; if the writer is
killed too, `tools.logs.recover` rebuilds a finished, indexed file from every good chunk.
"""

from __future__ import annotations

import os
import pickle
import select
import subprocess
import sys
import time
from pathlib import Path

from .writer import CLOCK, SCENERY, SCHEMAS, LogFile
from .writer_process import LENGTH

try:
    import fcntl
except ImportError:  # Windows: no pipe sizing, the default buffer
    fcntl = None

BATCH = 64  # messages handed to the writer at once
BATCH_AGE = 0.05  # s: or when the oldest waiting is this old (a realtime run's data on disk)
PIPE_BYTES = 1 << 20  # the pipe's buffer (Linux): seconds of a 500 Hz run's log
ANSWER_WITHIN = 60.0  # s: the writer opens the file, or finishes it, within this
MAGIC = b"\x89MCAP0\r\n"  # an MCAP file starts with it, and a finished one ends with it


def unwritable(errno: int, text: str, filename: str | None) -> OSError:
    """The OSError of a log that cannot be written (its path, the disk; errno's own subclass,
    FileNotFoundError and the like), marked `log_unwritable`: raised wherever the log is
    handed a message, inside a control cycle too (the raw frames' tap), it is the
    environment's failure and not the bus's (tools.daemon.loop)."""
    err = OSError(errno, text, filename)
    err.log_unwritable = True
    return err


class McapLog:
    """A run log being written. `write` is cheap; `close` finishes the file and raises if the
    writer failed. `background`: the writer process takes only the cores' idle time (a
    lockstep run's log; tools.logs.writer_process says why), unless SEA_LOG_BACKGROUND=0 is set."""

    def __init__(self, path: str | Path | None, metadata: dict[str, dict[str, str]] | None = None,
                 process: bool = True, live: tuple[str, int] | None = None,
                 can_frames: bool = False, publish_listener=None,
                 background: bool = False):
        self.path = Path(path) if path is not None else None
        self.written = 0
        self.live_port: int | None = None
        self._batch: list = []
        self._batch_start = 0.0
        self._proc = None
        self._ready = False
        self._broken = False  # the writer failed, and that was raised
        self.background = background and os.environ.get("SEA_LOG_BACKGROUND", "1") != "0"
        options = {"can_frames": can_frames, "publish_listener": publish_listener}
        self._inline = None if process else LogFile(self.path, metadata, live, **options)
        if not process:
            self.live_port = self._inline.port
        if process:
            # the writer's imports (about 0.1 s) overlap the daemon's discovery: its "ready"
            # is read at the first hand-over after it came, or at close (flush)
            # background: a lockstep run's writer takes the cores' idle time
            #   (tools.logs.writer_process)
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "tools.logs.writer_process",
                 *["--background"] * self.background],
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
        """The world's solids (sim.world.solids.Scenery.as_dict()): `/world` messages that carry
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
                self._failed({"error": f"the log writer did not answer within {ANSWER_WITHIN:g} s"})
        answer = self._read_answer()
        if "error" in answer or not answer:
            self._failed(answer)
        return answer

    def _read_answer(self) -> dict:
        try:
            return pickle.load(self._proc.stdout)
        except (EOFError, pickle.UnpicklingError, ValueError):  # ValueError: a closed pipe
            return {}

    def _failed(self, answer: dict | None = None) -> None:
        """Raise what the writer failed with: an OSError where it could not open the file or
        the live view (the environment's), else a RuntimeError. Said once: `close` after it
        has nothing more to say (the first error is the one a caller sees)."""
        if answer is None:  # what it said before it went, if anything
            answer = self._read_answer()
        code = self._proc.wait()
        self._broken = True
        try:
            self._proc.stdin.close()
        except OSError:  # a broken pipe's last bytes
            pass
        if answer.get("errno") is not None:
            raise unwritable(answer["errno"], answer["error"], answer.get("filename"))
        what = f"writing {self.path}" if self.path else "the live view"
        why = answer.get("error")
        raise RuntimeError(f"{what} failed: {why or f'the log writer exited with {code}'}")

    def close(self) -> None:
        """Write what is queued, the summary and the footer."""
        if self._inline is not None:
            self._inline.finish()
            return
        if self._proc.stdin.closed or self._broken:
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
