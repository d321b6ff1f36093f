"""A minimal client of Foxglove's WebSocket protocol (ws-protocol v1, as foxglove-sdk serves
it), for the live-view tests: the `websockets` package, the protocol's JSON control messages
and its binary message-data frames, decoded with the schemas the server advertises."""

from __future__ import annotations

import base64
import json
import struct
import time
from types import SimpleNamespace

from websockets.sync.client import connect

from tools.logs.protobuf import Decoder

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01  # opcode of a binary message-data frame (server to client)
CLIENT_MESSAGE_DATA = 0x01  # opcode of a client's binary message-data frame


class LiveClient:
    def __init__(self, url: str, timeout: float = 10.0):
        self._connection = connect(url, subprotocols=SUBPROTOCOLS, open_timeout=timeout,
                                   close_timeout=2)
        self.ws = self._connection.__enter__()
        self.channels: dict[int, dict] = {}  # channel id: the advertised channel
        self.server_info: dict | None = None
        self._subs: dict[int, int] = {}  # subscription id: channel id
        self._decoder = Decoder()

    def close(self) -> None:
        self._connection.__exit__(None, None, None)

    def _control(self, msg: dict) -> None:
        if msg.get("op") == "serverInfo":
            self.server_info = msg
        elif msg.get("op") == "advertise":
            for ch in msg["channels"]:
                self.channels[ch["id"]] = ch

    def wait_for_topics(self, topics: set[str], timeout: float = 10.0) -> dict[str, dict]:
        """The advertised channels of `topics`, by topic, once all are advertised."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            have = {ch["topic"]: ch for ch in self.channels.values()}
            if topics <= set(have):
                return {t: have[t] for t in topics}
            frame = self.ws.recv(timeout=max(0.01, end - time.monotonic()))
            if isinstance(frame, str):
                self._control(json.loads(frame))
        raise AssertionError(f"never advertised: {sorted(topics - set(have))}")

    def subscribe(self, channel: dict) -> None:
        sid = len(self._subs) + 1
        self._subs[sid] = channel["id"]
        self.ws.send(json.dumps({"op": "subscribe",
                                 "subscriptions": [{"id": sid, "channelId": channel["id"]}]}))

    def publish(self, topic: str, message: dict, channel_id: int = 1) -> None:
        """Advertise `topic` as a client channel (JSON) and send one message on it, as
        Foxglove's Publish panel does."""
        self.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": channel_id, "topic": topic, "encoding": "json", "schemaName": ""}]}))
        self.ws.send(struct.pack("<BI", CLIENT_MESSAGE_DATA, channel_id)
                     + json.dumps(message).encode())

    def messages(self, count: int, timeout: float = 20.0) -> list[tuple[str, int, dict]]:
        """(topic, log time ns, decoded message) of the next `count` message-data frames."""
        out = []
        end = time.monotonic() + timeout
        while len(out) < count:
            if time.monotonic() > end:
                raise AssertionError(f"{len(out)} of {count} messages within {timeout} s")
            frame = self.ws.recv(timeout=max(0.01, end - time.monotonic()))
            if isinstance(frame, str):
                self._control(json.loads(frame))
                continue
            if frame[0] != MESSAGE_DATA:
                continue
            sid, log_time = struct.unpack_from("<IQ", frame, 1)
            ch = self.channels[self._subs[sid]]
            payload = frame[13:]
            if ch["encoding"] == "json":
                msg = json.loads(payload)
            else:
                schema = SimpleNamespace(id=ch["id"], name=ch["schemaName"], encoding=ch[
                    "schemaEncoding"], data=base64.b64decode(ch["schema"]))
                msg = self._decoder.decode(schema, ch["encoding"], payload)
            out.append((ch["topic"], log_time, msg))
        return out
