"""Raw CAN frames into the run's log (the `/can` channel), from whichever bus the run uses."""

from __future__ import annotations

import threading

import can

from sea_modules.bus import open_bus

from ..logs.run_log import McapLog


class CanCapture(can.Listener):
    """Every frame seen on the bus, handed to the log in batches of about 0.1 s: [time on the
    run's clock, arbitration id, data as hex]. The run's clock is the loop's (simulated time in
    lockstep), so bus load per second is per second of the robot's time; frames within one
    cycle keep their order 1 us apart."""

    def __init__(self, log: McapLog, clock):
        self.log, self.clock = log, clock
        self._frames: list = []
        self._batch_start = 0.0
        self._last = -1.0
        self.count = 0

    def on_message_received(self, msg: can.Message) -> None:
        # on the loop's thread (in-process bus), for every frame: keep it to a tuple, the
        # writer makes the JSON
        t = self.clock()
        after = self._last + 1e-6
        if t < after:
            t = after
        self._last = t
        self._frames.append((t, msg.arbitration_id, bytes(msg.data)))
        self.count += 1
        if t - self._batch_start >= 0.1:
            self.flush()

    def flush(self) -> None:
        if self._frames:
            frames, self._frames = self._frames, []
            self._batch_start = frames[-1][0]
            self.log.write("/can", frames[0][0], frames)


class Capture:
    """Raw frames into the log from whichever bus the run uses: the in-process bus's taps, or
    a second connection to the bus read by a thread of its own. That thread ends quietly when
    its bus fails (the peer went away): the loop's own connection fails too and says so, once
    (python-can's Notifier would print the error's traceback from its thread)."""

    def __init__(self, log: McapLog, bus, sim, spec: str | None):
        self.loop = None  # the ControlLoop, once it exists: its clock is the log's
        self.before = 0.0  # the run's clock before there is a loop (setup), s
        self.capture = CanCapture(log, lambda: self.loop.t if self.loop else self.before)
        self.bus, self.listener, self.reader = bus, None, None
        self._stop = threading.Event()
        if sim is not None:
            bus.taps.append(self.capture.on_message_received)
        else:
            self.listener = open_bus(spec)
            self.reader = threading.Thread(target=self._read, daemon=True,
                                           name=f"the log's reader of {spec}")
            self.reader.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.listener.recv(0.05)
            except Exception:  # noqa: BLE001 (the bus is gone; the loop reports it)
                return
            if msg is not None:
                self.capture.on_message_received(msg)

    def stop(self) -> None:
        if self.reader is not None:
            self._stop.set()
            self.reader.join(1.0)
            self.listener.shutdown()
        self.capture.flush()

    def detach(self) -> None:
        if self.reader is None:
            self.bus.taps.remove(self.capture.on_message_received)
