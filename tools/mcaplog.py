"""MCAP run logs (docs/daemon.md, "Logs"): JSON-schema channels Foxglove plots without extensions.

Writing stays off the control loop's hot path. The loop hands each message (topic, time,
dict) to a queue. A writer thread encodes it to JSON and adds it to the file. The queue is
bounded (BACKLOG messages): when the writer falls that far behind, `write` waits for it rather
than drop a message or let memory grow. A lockstep run, which outpaces the writer, is then paced
by it; a realtime run waits only if the disk stalls, and the loop counts the overruns.

The file is written in chunks of 32 KiB (zstd). A completed chunk is flushed to disk, so a
SIGKILL loses at most the chunk being filled. `recover` rebuilds a finished, indexed file from
every complete chunk of a killed one. `read_messages` reads a file's records linearly, which
also works on a file that is still being written or was never finished (with mcap 1.6,
`get_summary()` fails on those, and mcap's NonSeekingReader sorts, so it reads the whole file
before it yields anything).
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from mcap.records import Channel, Header, Message, Metadata
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

CHUNK = 32 * 1024
BATCH = 32  # messages the writer takes at once before it hands the GIL back
BACKLOG = 2048  # messages queued at most (a few MB); bench/soak.py measured why

_ARRAY = {"type": "array", "items": {"type": "number"}}
SCHEMAS = {
    "/joints": {"title": "sea.Joints", "type": "object", "properties": {
        "setpoint": _ARRAY, "position": _ARRAY, "deflection": _ARRAY, "torque": _ARRAY,
        "status": {"type": "array", "items": {"type": "integer"}},
        "fresh": {"type": "array", "items": {"type": "boolean"}}}},
    "/shape": {"title": "sea.Shape", "type": "object", "properties": {
        "names": {"type": "array", "items": {"type": "string"}}, "sigma_0": _ARRAY,
        "sigma_d": _ARRAY, "force": _ARRAY, "projected": _ARRAY}},
    "/loop": {"title": "sea.Loop", "type": "object", "properties": {
        "cycle": {"type": "integer"},
        "phase": {"type": "string", "description": "start, run (control) or stop (ramp-out)"},
        "execution": {"type": "number"}, "lateness": {"type": "number"},
        "period": {"type": "number"}, "realtime": {"type": "boolean"},
        "skipped": {"type": "integer", "description": "periods skipped after this cycle"},
        "missing": {"type": "integer", "description": "modules without usable feedback"},
        "implausible": {"type": "integer"}, "limited": {"type": "integer"}}},
    "/events": {"title": "sea.Event", "type": "object", "properties": {
        "level": {"type": "string"}, "kind": {"type": "string"}, "text": {"type": "string"}}},
    "/can": {"title": "sea.CanFrames", "type": "object", "properties": {
        "frames": {"type": "array", "items": {"type": "array"},
                   "description": "[time s, arbitration id, data hex] per frame"}}},
    "/world": {"title": "sea.World", "type": "object", "properties": {
        "modules": {"type": "array", "items": _ARRAY}, "com": _ARRAY}},
}


class McapLog:
    """A run log being written. `write` is cheap and thread-safe; `close` finishes the file.

    `background` (the default) encodes and writes in a thread of its own, so a realtime loop
    never waits on the disk. A lockstep run has no deadline, and there the thread only costs:
    each of pymunk's C calls lets go of the GIL and must win it back from the writer.
    `background=False` writes in the caller's thread instead."""

    def __init__(self, path: str | Path, metadata: dict[str, dict[str, str]] | None = None,
                 background: bool = True):
        self.path = Path(path)
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, chunk_size=CHUNK, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="shape-compliance")
        self._channels: dict[str, int] = {}
        for topic, schema in SCHEMAS.items():
            sid = self._writer.register_schema(schema["title"], "jsonschema",
                                               json.dumps(schema).encode())
            self._channels[topic] = self._writer.register_channel(topic, "json", sid)
        for name, data in (metadata or {}).items():
            self._writer.add_metadata(name, {k: str(v) for k, v in data.items()})
        self._queue: queue.SimpleQueue = queue.SimpleQueue()  # C, lock-free put: the fast path
        self._room = threading.Condition()  # the slow path, only when the backlog is full
        self._full = False
        self.written = 0
        self.error: BaseException | None = None
        self._inline = None if background else threading.Lock()
        self._written_bytes = 0
        self._thread = threading.Thread(target=self._drain, name="McapLog", daemon=True)
        if background:
            self._thread.start()

    def write(self, topic: str, t: float, message) -> None:
        """Queue one message at time t (s, the run's clock): a dict, or for /can a list of
        (time s, arbitration id, data bytes), which the writer thread turns into JSON."""
        if topic not in self._channels:
            raise ValueError(f"no channel {topic!r}; channels: {', '.join(self._channels)}")
        self._put((topic, t, message))

    def add_metadata(self, name: str, data: dict) -> None:
        """Queue a metadata record (MCAP allows them anywhere; `read_metadata` keeps the last
        of a name)."""
        self._put((None, name, {k: str(v) for k, v in data.items()}))

    def _put(self, item) -> None:
        """Queue an item. With BACKLOG items waiting, first wait until the writer has drained
        half of them; a dead writer is an error, not a hang. Without a background thread,
        write it now."""
        if self._inline is not None:
            with self._inline:
                self._write(self._writer, self._channels, item)
                self._flush_chunks()
            return
        if self._queue.qsize() >= BACKLOG:
            with self._room:
                self._full = True
                while self._queue.qsize() >= BACKLOG // 2:
                    if not self._thread.is_alive():
                        raise RuntimeError(f"writing {self.path} failed: {self.error!r}") \
                            from self.error
                    self._room.wait(0.5)
        self._queue.put(item)

    def _make_room(self) -> None:
        """Writer side: wake a waiting `_put` once half the backlog is written."""
        if self._full and self._queue.qsize() < BACKLOG // 2:
            with self._room:
                self._full = False
                self._room.notify_all()

    def _drain(self) -> None:
        """The writer thread: encode and write what is queued, a batch at a time."""
        w, chan = self._writer, self._channels
        try:
            while True:
                batch = [self._queue.get()]
                while len(batch) < BATCH:
                    try:
                        batch.append(self._queue.get_nowait())
                    except queue.Empty:
                        break
                self._make_room()
                for item in batch:
                    if item is None:
                        return
                    self._write(w, chan, item)
                self._flush_chunks()
                # hand the GIL back after each batch: a loop thread waiting for it would
                # otherwise wait for the switch interval while this thread encodes
                time.sleep(0)
        except BaseException as exc:  # surfaced by close()
            self.error = exc

    def _flush_chunks(self) -> None:
        """A chunk went out: put it on the disk (a killed run keeps every finished chunk)."""
        if self._file.tell() != self._written_bytes:
            self._file.flush()
            self._written_bytes = self._file.tell()

    def _write(self, w: Writer, chan: dict[str, int], item) -> None:
        topic, t, message = item
        if topic is None:  # a metadata record: (None, name, data)
            w.add_metadata(t, message)
            return
        ns = int(round(t * 1e9))
        if isinstance(message, list):  # raw /can frames (t, id, bytes): JSON here
            message = {"frames": [[round(ft, 6), fid, data.hex()] for ft, fid, data in message]}
        w.add_message(chan[topic], ns, json.dumps(message).encode(), ns)
        self.written += 1

    def close(self) -> None:
        """Write what is queued, the summary and the footer."""
        if self._thread.is_alive():
            self._queue.put(None)  # past any backlog: close never waits on a full queue
            self._thread.join()
        self._writer.finish()
        self._file.close()
        if self.error is not None:
            raise RuntimeError(f"writing {self.path} failed: {self.error!r}") from self.error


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
    log = McapLog(dst, read_metadata(src))
    count = 0
    for topic, t, message in read_messages(src):
        if topic in SCHEMAS:
            log.write(topic, t, message)
            count += 1
    log.close()
    return count
