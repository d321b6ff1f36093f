"""`sea log serve`: a run's log replayed to Foxglove's live view, as a run with `--live` serves
it: the same channels with the file's own schemas, each message at its recorded pace (or
`speed` times it), through foxglove-sdk's WebSocket server. The replay starts when a viewer
first subscribes to a channel (so it sees the run from its start), and the server stays up
after it until stopped, so the viewer keeps what it was shown. A killed, unfinished log
replays up to its last complete chunk."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import foxglove
from foxglove.websocket import ServerListener
from mcap.records import Channel, Message, Schema

from .live_view import LIVE_NAME, start_live
from .reader import records


class Replay:
    """The log's channels on a server of their own; `run` sends the messages."""

    def __init__(self, path: str | Path, host: str, port: int):
        self.path = Path(path)
        self.context = foxglove.Context()
        self.subscribed = threading.Event()
        self.server = start_live(f"{LIVE_NAME} replay of {self.path.name}", host, port,
                                 self.context, listener=_FirstSubscriber(self.subscribed))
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
        self._advertise()
        while not (self.subscribed.is_set() or stop.wait(0.05)):
            pass
        while not stop.is_set():
            n = self._pass(stop, speed)
            if on_pass is not None:
                on_pass(n)
            if not loop or n == 0:
                break
        stop.wait()  # the viewer keeps its connection (and what it was shown) until the end

    def _advertise(self) -> None:
        """The file's channels, before any message: what a viewer subscribes to."""
        schemas: dict[int, Schema] = {}
        for record in records(self.path):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel) and record.id not in self.channels:
                self._channel(record, schemas.get(record.schema_id))

    def _channel(self, record: Channel, s: Schema | None) -> None:
        schema = None if s is None else foxglove.Schema(name=s.name, encoding=s.encoding,
                                                        data=s.data)
        self.channels[record.id] = foxglove.Channel(
            record.topic, schema=schema, message_encoding=record.message_encoding,
            context=self.context)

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
                self._channel(record, schemas.get(record.schema_id))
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


class _FirstSubscriber(ServerListener):
    """foxglove-sdk's server listener: sets `event` when a viewer subscribes to a channel."""

    def __init__(self, event: threading.Event):
        self.event = event

    def on_subscribe(self, client, channel) -> None:
        self.event.set()
