"""The daemon's command channel (`sea control --command-socket PATH`): a Unix domain socket,
owner-only (mode 0600), speaking newline-delimited JSON, one reply per request.

Requests (docs/daemon.md, "Steering"):
- `{"op": "set", "params": {"kappa": 0.3, "omega": 0.8}}`: new targets for the gait's
  steerable parameters (controller/steering.py). Taken whole or refused whole:
  `{"ok": true, "targets": {...}}` or `{"ok": false, "error": "..."}`.
- `{"op": "get"}`: `{"ok": true, "values": {...}, "targets": {...}, "limits": {...}, "t": s}`.
- `{"op": "watch", "every": 0.1}`: a `get` reply every `every` s of wall time until the client
  goes.
- `{"op": "step", "params": {...}}`, with `--command-sync PERIOD`: the run waits at every PERIOD
  s of its clock (a tick) for a planner. A step gives the targets (optional) at the tick where
  the run waits and releases it; the reply is the state at the next tick, with the robot's
  `pose` (the simulator's truth standing in for localisation: `com`, `modules`). So a planner
  runs in lockstep with a lockstep simulation, deterministically.

A command is checked in the server's thread and handed to the control loop, which applies it at
its next cycle (`take`), and logs it on `/command` with the run's time. A second daemon on the
same path is refused (`CommandSocketBusy`); a socket file left by a daemon that died is
replaced.
"""

from __future__ import annotations

import json
import os
import queue
import secrets
import socket
import stat
import threading
import time
from pathlib import Path

from tools.daemon.unix_path import bind, connect

MAX_REQUEST = 64 * 1024  # bytes of one request line
SYNC_WAIT = 60.0  # s a synchronised run waits at a tick for its planner


class CommandSocketBusy(OSError):
    """Another daemon serves commands on this path."""


def default_socket_path() -> str:
    """$XDG_RUNTIME_DIR/sea-control.sock (a per-user folder), else one in /tmp per user."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    if base and os.path.isdir(base):
        return os.path.join(base, "sea-control.sock")
    return f"/tmp/sea-control-{os.getuid()}.sock"


def _busy(path: str) -> CommandSocketBusy:
    return CommandSocketBusy(f"another daemon serves commands on {path}: stop it, or give "
                             "--command-socket another path")


class CommandServer:
    """Serves `steered` (a controller.steering.SteeredController) on `path`."""

    def __init__(self, path: str | Path, steered, sync: float | None = None, pose=None):
        self.path = str(path)
        self.steered = steered
        if sync is not None and not sync > 0:
            raise ValueError(f"the sync period must be positive, not {sync!r}")
        self.sync = sync  # s of run time between the pauses where a planner steps the run
        self.pose = pose  # () -> the robot's pose for the replies (the simulator's truth)
        self._tick = threading.Condition()
        self._ticks = 0  # pauses reached so far
        self._paused = False
        self._next_tick = 0.0
        self._done = False
        self._pending: queue.Queue = queue.Queue()  # (command, reply queue) for the loop
        self._log: list[dict] = []  # /command records, for the loop to write
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.t = 0.0  # the run's time at the loop's last cycle
        self._sock = self._listen()
        self._thread = threading.Thread(target=self._serve, name="sea-commands", daemon=True)
        self._thread.start()

    def _listen(self) -> socket.socket:
        if os.path.exists(self.path) or os.path.islink(self.path):
            if not stat.S_ISSOCK(os.lstat(self.path).st_mode):
                raise CommandSocketBusy(f"{self.path} exists and is not a socket: give "
                                        "--command-socket another path")
            probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                connect(probe, self.path)
            except ConnectionRefusedError:  # nobody answers: a daemon that died left it
                os.unlink(self.path)
            else:
                raise _busy(self.path)
            finally:
                probe.close()
        # Bound and listening under a name of its own first, then linked to the path: the
        # path appears only once it accepts (a client that connects as soon as it sees the
        # file is never refused), and link() fails where another daemon got there first.
        staging = os.path.join(os.path.dirname(os.path.abspath(self.path)),
                               f".sea-{secrets.token_hex(4)}")
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        old = os.umask(0o177)  # the socket is created 0600: this user only
        try:
            bind(sock, staging)
        except BaseException:
            sock.close()
            raise
        finally:
            os.umask(old)
        try:
            os.chmod(staging, 0o600)
            sock.listen(8)
            os.link(staging, self.path)
        except FileExistsError:
            sock.close()
            raise _busy(self.path) from None
        except BaseException:
            sock.close()
            raise
        finally:
            os.unlink(staging)
        sock.settimeout(0.2)
        return sock

    # ------------------------------------------------------------------ the loop's side
    def take(self, t: float) -> list[dict]:
        """Apply the commands waiting (in the loop's thread, at a cycle's start, run time t);
        returns the /command records of this and of refused ones since the last call. With
        `sync`, the run waits here at every tick for a planner's `step`."""
        self.t = t
        self._apply()
        if self.sync is not None and t + 1e-9 >= self._next_tick:
            sync = self.sync
            self._pause()  # sets self.sync to None if no planner stepped in time
            self._apply()  # what the step brought
            self._next_tick += sync * max(1, round((t - self._next_tick) / sync) + 1)
        with self._lock:
            out, self._log = self._log, []
        return out

    def _pause(self) -> None:
        """Wait, at a tick, until a planner's `step` releases the run (SYNC_WAIT s at most:
        then the run goes on unsynchronised, as a robot whose planner went silent would)."""
        with self._tick:
            self._paused = True
            self._ticks += 1
            self._tick.notify_all()
            released = self._tick.wait_for(lambda: not self._paused, SYNC_WAIT)
            if not released:
                self._paused = False
                self.sync = None
                self._record({"op": "step"}, False, f"no planner stepped the run within "
                             f"{SYNC_WAIT:g} s: it goes on without one")

    def _apply(self) -> None:
        t = self.t
        while True:
            try:
                command, reply = self._pending.get_nowait()
            except queue.Empty:
                break
            try:
                targets = self.steered.command(command)
            except ValueError as exc:  # checked already; a second check cannot pass it by
                reply.put({"ok": False, "error": str(exc)})
                self._record(command, False, str(exc))
            else:
                reply.put({"ok": True, "targets": targets, "t": t})
                self._record(command, True, "")

    def _record(self, command, accepted: bool, why: str) -> None:
        with self._lock:
            self._log.append({"params": command, "accepted": accepted, "reason": why,
                              "values": dict(self.steered.steering.values)})

    # ------------------------------------------------------------------ clients
    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._sock.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            threading.Thread(target=self._client, args=(conn,), daemon=True).start()

    def _client(self, conn: socket.socket) -> None:
        try:
            with conn, conn.makefile("rwb") as f:
                while not self._stop.is_set():
                    line = f.readline(MAX_REQUEST + 1)
                    if not line:
                        return
                    for reply in self._answer(line):
                        f.write(json.dumps(reply).encode() + b"\n")
                        f.flush()
        except OSError:  # the client went (a watch ends that way)
            return

    def _answer(self, line: bytes):
        """The replies to one request line (a generator: `watch` goes on)."""
        if len(line) > MAX_REQUEST:
            yield {"ok": False, "error": f"a request is one JSON line under {MAX_REQUEST} bytes"}
            return
        try:
            request = json.loads(line)
            op = request["op"]
        except (ValueError, TypeError, KeyError):
            yield {"ok": False, "error": 'not a request: one JSON object per line, with "op" '
                   '("set", "get" or "watch")'}
            return
        if op == "get":
            yield self.state()
        elif op == "set":
            yield self._set(request.get("params"))
        elif op == "step":
            yield self._step(request.get("params"))
        elif op == "watch":
            every = float(request.get("every", 0.1))
            while not self._stop.is_set():
                yield self.state()
                time.sleep(max(0.01, every))
        else:
            yield {"ok": False, "error": f"unknown op {op!r}: set, get or watch"}

    def _step(self, params) -> dict:
        """A planner's step (with `sync`): its targets taken at the tick where the run waits,
        then the run released to the next tick; the reply is the state there."""
        if self.sync is None:
            return {"ok": False, "error": "this daemon does not wait for a planner: start it "
                    "with --command-sync PERIOD"}
        command = None
        if params:
            try:
                command = self.steered.check(params)
            except ValueError as exc:
                self._record(params, False, str(exc))
                return {"ok": False, "error": str(exc)}
        with self._tick:
            if not self._tick.wait_for(lambda: self._paused or self._done, SYNC_WAIT):
                return {"ok": False, "error": f"the run reached no tick within {SYNC_WAIT:g} s"}
            if self._done:
                return {"ok": False, "error": "the run has ended", "done": True}
            if command is not None:
                self._pending.put((command, queue.Queue()))
            reached = self._ticks
            self._paused = False
            self._tick.notify_all()
            self._tick.wait_for(lambda: self._ticks > reached or self._done, SYNC_WAIT)
            if self._done:
                return {"ok": False, "error": "the run has ended", "done": True}
            return self.state()

    def _set(self, params) -> dict:
        try:
            command = self.steered.check(params)
        except ValueError as exc:
            self._record(params, False, str(exc))
            return {"ok": False, "error": str(exc)}
        reply: queue.Queue = queue.Queue()
        self._pending.put((command, reply))
        try:
            return reply.get(timeout=5.0)
        except queue.Empty:
            return {"ok": False, "error": "the control loop did not take the command within "
                    "5 s (is it running?)"}

    def state(self) -> dict:
        s = self.steered.steering
        out = {"ok": True, "t": round(self.t, 4), "values": dict(s.values),
               "targets": dict(s.targets),
               "limits": {k: vars(v) for k, v in s.limits.items()}}
        hold = self.steered.hold
        if hold is not None:  # the held heading: its target, and the estimate it steers by
            out["values"]["heading"] = hold.heading
            out["targets"]["heading"] = hold.target
        if self.steered.estimated_heading is not None:  # the host's estimate (IMUs on)
            out["estimate"] = {"heading": self.steered.estimated_heading}
        if self.pose is not None and self._paused:
            out["pose"] = self.pose()  # read while the loop waits at a tick
        return out

    def finish(self) -> None:
        """The run's control is over: a planner waiting for a tick is told so."""
        with self._tick:
            self._done = True
            self._paused = False
            self._tick.notify_all()

    def close(self) -> None:
        self.finish()
        self._stop.set()
        try:  # the path goes first: a client never finds it there with nobody listening
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        self._sock.close()
