"""An in-process bus with the simulated modules on its far side, answering in the sender's
thread: no simulator thread, so no GIL hand-overs between the control loop and the physics.

`pair(modules_factory)` returns the host's end, a python-can `BusABC` that `ModuleGroup` takes
like any bus. Every frame the host sends goes straight to `SimulatedModules.deliver`, which
acts on it at once: a SYNC advances the physics by one control period, as in lockstep. The
modules' answers wait in the host end's queue for the driver's receiver. In a realtime loop the
physics is therefore paced by the loop's own deadlines, one period per SYNC. `taps` are
callables that see every frame in both directions, which is how the daemon logs raw frames.

The host's end is a `LockstepBus` (sea_modules.protocol.lockstep): `frames_answered` and
`frames_read` count the frames queued for the host and handed to its reader. Since `send()`
returns only after the modules have acted, the driver knows when every answer to a SYNC is in,
and lost feedback costs it no wait. It takes those answers in its own thread
(`take_answers()`), so the modules' frames are queued without waking anyone: `recv()` polls
the queue (every IDLE) for what the modules send on their own. The answers to a send wait
apart for its sender, so a receiver thread that wins the GIL in the middle of a cycle does not
take them; `recv()` hands them out too once IDLE has passed (a sender that never takes them).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable

import can

from sea_modules.protocol.lockstep import LockstepBus

IDLE = 0.01  # s: how often silent modules get to run their clocks

class HostEnd(can.BusABC, LockstepBus):
    def __init__(self, channel: str = "inprocess", **kwargs):
        self._queue: deque = deque()  # the modules' frames for the host; appends wake no one
        self._answers: deque = deque()  # those queued while acting on a send(): the sender's
        self._sending = False
        self.taps: list[Callable[[can.Message], None]] = []
        self.modules = None  # set by pair(): anything with deliver(msg) and idle()
        self.frames_answered = 0  # frames the modules have queued for the host
        self.frames_read = 0  # frames recv() has handed out
        self._lock = threading.Lock()
        self._read_lock = threading.Lock()  # the receiver and take_answers() both read
        self._last_send = 0.0  # perf_counter of the host's last frame
        self.channel_info = f"in-process simulated modules ({channel})"
        super().__init__(channel=channel, **kwargs)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        for tap in self.taps:
            tap(msg)
        with self._lock:
            self._sending = True
            try:
                self.modules.deliver(msg)  # which runs the modules' clocks too
            finally:
                self._sending = False
        self._last_send = time.perf_counter()

    def _recv_internal(self, timeout: float | None):
        """The modules' next frame. While nothing comes, let the modules keep their own time
        (heartbeats, boot-up): a real module talks even when the host is silent."""
        end = None if timeout is None else time.perf_counter() + timeout
        while True:
            if self._queue or (self._answers and time.perf_counter() - self._last_send >= IDLE):
                with self._read_lock:  # answers the sender did not take: anyone's, as on a bus
                    source = self._queue or self._answers
                    if source:
                        self.frames_read += 1
                        return source.popleft(), False
            if time.perf_counter() - self._last_send >= IDLE:  # the host is silent: tick
                with self._lock:
                    self.modules.idle()
                if self._queue:
                    continue
            left = IDLE if end is None else min(IDLE, end - time.perf_counter())
            if left <= 0:
                return None, False
            time.sleep(left)

    def take_answers(self) -> list[can.Message]:
        out = []
        with self._read_lock:  # popleft, not a copy and clear: an idle() may append meanwhile
            for queued in (self._answers, self._queue):
                while queued:
                    out.append(queued.popleft())
            self.frames_read += len(out)
        return out

    def shutdown(self) -> None:
        """Shut the host's end and the modules' end with it: the pair is one bus."""
        super().shutdown()
        if self.modules is not None:
            self.modules.bus.shutdown()

    def answer(self, msg: can.Message) -> None:
        """A frame from the modules."""
        for tap in self.taps:
            tap(msg)
        self.frames_answered += 1
        (self._answers if self._sending else self._queue).append(msg)

    def answer_all(self, msgs: list[can.Message]) -> None:
        """Frames from the modules, in order: `answer` for each, in one call."""
        for tap in self.taps:
            for msg in msgs:
                tap(msg)
        self.frames_answered += len(msgs)
        (self._answers if self._sending else self._queue).extend(msgs)


class ModuleEnd(can.BusABC):
    """The modules' end: what they send lands in the host's queue."""

    def __init__(self, host: HostEnd, **kwargs):
        self.host = host
        self.channel_info = host.channel_info
        super().__init__(channel=host.channel_info, **kwargs)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.host.answer(msg)

    def send_all(self, msgs: list[can.Message]) -> None:
        """Several frames in order, as many `send`s would (the modules' FEEDBACK at a SYNC)."""
        self.host.answer_all(msgs)

    def _recv_internal(self, timeout: float | None):
        return None, False  # frames reach the modules through deliver(), never here


def pair(make_modules: Callable[[can.BusABC], object], channel: str = "inprocess"):
    """(host bus, modules): `make_modules(bus)` builds the SimulatedModules on the modules' end."""
    host = HostEnd(channel)
    modules = make_modules(ModuleEnd(host))
    host.modules = modules
    modules.boot_in_process()
    return host, modules
