"""A client of the daemon's command channel (tools/daemon/commands.py): what a planner calls to
steer a running gait, with no bus access.

    with SteerClient("/run/user/1000/sea-control.sock") as c:
        c.set(kappa=0.3, omega=0.8)      # {"targets": {...}, "t": ...}; ValueError if refused
        c.get()["values"]                # the parameters now
        for state in c.watch(0.2): ...   # every 0.2 s
"""

from __future__ import annotations

import json
import socket
from collections.abc import Iterator

from tools.daemon.unix_path import connect


class SteerRefused(ValueError):
    """The daemon refused the command (whole): the reason is the message."""


class SteerClient:
    def __init__(self, path: str, timeout: float = 10.0):
        self.path = path
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._sock.settimeout(timeout)
        try:
            connect(self._sock, path)
        except OSError as exc:
            self._sock.close()
            raise OSError(exc.errno, f"no daemon answers on {path} ({exc.strerror}): is `sea "
                          "control --command-socket` running?") from None
        self._file = self._sock.makefile("rwb")

    def __enter__(self) -> "SteerClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._file.close()
        self._sock.close()

    def request(self, request: dict) -> dict:
        self._file.write(json.dumps(request).encode() + b"\n")
        self._file.flush()
        return self._reply()

    def _reply(self) -> dict:
        line = self._file.readline()
        if not line:
            raise ConnectionError(f"the daemon on {self.path} closed the connection")
        return json.loads(line)

    def set(self, **params: float) -> dict:
        reply = self.request({"op": "set", "params": params})
        if not reply.get("ok"):
            raise SteerRefused(reply.get("error", "refused"))
        return reply

    def step(self, **params: float) -> dict:
        """With a daemon started with --command-sync: give targets (or none) at the tick where
        the run waits, and get the state (pose included) at the next one."""
        reply = self.request({"op": "step", "params": params})
        if not reply.get("ok") and not reply.get("done"):
            raise SteerRefused(reply.get("error", "refused"))
        return reply

    def get(self) -> dict:
        return self.request({"op": "get"})

    def watch(self, every: float = 0.1) -> Iterator[dict]:
        self._file.write(json.dumps({"op": "watch", "every": every}).encode() + b"\n")
        self._file.flush()
        while True:
            yield self._reply()
