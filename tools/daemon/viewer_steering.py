"""Steering from the live view: what a Foxglove viewer publishes on `/steer` goes to the
daemon's command socket (tools/daemon/commands.py), as any client's request would
(docs/daemon.md, "Live view"). The log's writer process serves the live view, so the listener
is handed to it (pickled) and talks to the socket from there."""

from __future__ import annotations

import json

from foxglove.websocket import ServerListener

from .steer_client import SteerClient

STEER_TOPIC = "/steer"  # a viewer publishes {"kappa": 0.3, ...} here to steer (JSON)


class SteerFromViewer(ServerListener):
    """foxglove-sdk's server listener: a Foxglove panel (Publish, or a script) that publishes
    JSON on STEER_TOPIC steers the daemon, through its command socket like any client; the
    outcome, taken or refused, is on `/command`."""

    def __init__(self, socket_path: str):
        self.socket_path = socket_path
        self._topics: dict[tuple[int, int], str] = {}

    def on_client_advertise(self, client, channel) -> None:
        self._topics[(client.id, channel.id)] = channel.topic

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self._topics.pop((client.id, client_channel_id), None)

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        if self._topics.get((client.id, client_channel_id)) != STEER_TOPIC:
            return
        try:
            params = json.loads(data)
            with SteerClient(self.socket_path) as steer:
                steer.request({"op": "set", "params": params})  # refusals go to /command
        except (ValueError, OSError):
            pass  # not JSON, or the daemon has gone: nothing to steer
