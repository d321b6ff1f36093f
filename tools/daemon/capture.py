"""Raw CAN frames into the run's log (the `/can` channel)."""

from __future__ import annotations

import can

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
