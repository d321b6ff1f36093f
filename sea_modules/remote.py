"""python-can-remote's client (`remote:ws://HOST:PORT`), as the daemon and `sea sim` need it
when the hub goes away: the failure is `PeerClosed` naming the hub (the cannelloni stream's
error too), not a websocket's or a socket's own, and closing a connection that is already dead
is quiet, so python-can's `BusABC.__del__` has nothing left to report."""

from __future__ import annotations

import can
from can_remote.client import RemoteBus
from can_remote.websocket import WebsocketClosed

from .cannelloni import PeerClosed


class HubClient(RemoteBus):
    """A connection to a python-can-remote hub (`sea bus hub`)."""

    def __init__(self, channel: str, **config):
        super().__init__(channel, **config)
        self.hub = channel if "://" in channel else f"ws://{channel}"

    def _gone(self, exc: BaseException) -> PeerClosed:
        why = getattr(exc, "strerror", None) or getattr(exc, "reason", None) or str(exc)
        return PeerClosed(f"the hub at {self.hub} went away ({why or type(exc).__name__})")

    def recv(self, timeout: float | None = None) -> can.Message | None:
        try:
            return super().recv(timeout)
        except (OSError, WebsocketClosed) as exc:
            raise self._gone(exc) from exc

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        try:
            super().send(msg, timeout)
        except (OSError, WebsocketClosed) as exc:
            raise self._gone(exc) from exc

    def shutdown(self) -> None:
        try:
            super().shutdown()
        except (OSError, WebsocketClosed):  # the hub is gone: nothing to say goodbye to
            can.BusABC.shutdown(self)
