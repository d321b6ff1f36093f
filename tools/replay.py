"""`sea log serve`: a run's log replayed to Foxglove's live view, as a run with `--live` serves
it: the same channels with the file's own schemas, each message at its recorded pace (or
`speed` times it), through foxglove-sdk's WebSocket server. A killed, unfinished log replays
up to its last complete chunk."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import foxglove
from mcap.records import Channel, Message, Schema

from .logfile import LIVE_NAME, start_live
from .mcaplog import records


class Replay:
    """The log's channels on a server of their own; `run` sends the messages."""

    def __init__(self, path: str | Path, host: str, port: int):
        self.path = Path(path)
        self.context = foxglove.Context()
        self.server = start_live(f"{LIVE_NAME} replay of {self.path.name}", host, port,
                                 self.context)
        self.channels: dict[int, foxglove.Channel] = {}
        self.sent = 0

    @property
    def port(self) -> int:
        return self.server.port

    def run(self, stop: threading.Event, speed: float = 1.0, loop: bool = False,
            on_pass=None) -> None:
        """Send the file's messages until its end (again and again with `loop`) or `stop`;
        `on_pass(n)` after each pass, with the messages sent in it."""
        if not speed > 0:
            raise ValueError(f"speed must be positive, got {speed!r}")
        while not stop.is_set():
            n = self._pass(stop, speed)
            if on_pass is not None:
                on_pass(n)
            if not loop or n == 0:
                return

    def _pass(self, stop: threading.Event, speed: float) -> int:
        schemas: dict[int, Schema] = {}
        first_ns = wall0 = None
        count = 0
        for record in records(self.path):
            if stop.is_set():
                break
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel) and record.id not in self.channels:
                s = schemas.get(record.schema_id)
                schema = None if s is None else foxglove.Schema(name=s.name, encoding=s.encoding,
                                                                data=s.data)
                self.channels[record.id] = foxglove.Channel(
                    record.topic, schema=schema, message_encoding=record.message_encoding,
                    context=self.context)
            elif isinstance(record, Message) and record.channel_id in self.channels:
                if first_ns is None:
                    first_ns, wall0 = record.log_time, time.monotonic()
                due = wall0 + (record.log_time - first_ns) / 1e9 / speed
                if stop.wait(max(0.0, due - time.monotonic())):
                    break
                self.channels[record.channel_id].base.log(record.data, record.log_time)
                count += 1
        self.sent += count
        return count

    def close(self) -> None:
        self.server.stop()
