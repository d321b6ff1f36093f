"""The receiver thread and the frames it dispatches (part of `ModuleGroup`): one thread owns
`bus.recv()`, and every frame goes through `_dispatch` under one lock."""

from __future__ import annotations

import time

import can

from ..protocol import (
    CONFIG_RSP, CYCLE_FRAMES, FAULT, HEARTBEAT, ID_RSP, TELEMETRY, FaultCode, InvalidFrame, State,
)
from ..protocol.frames import ID_TABLE
from ..records import FaultEvent, Heartbeat
from .errors import DriverError

_CYCLE_FRAMES = {id(spec) for spec in CYCLE_FRAMES}  # (a FrameSpec is not hashable)


class Receiver:
    """Mixed into ModuleGroup (sea_modules.driver.group), whose state it shares."""

    def _receive_loop(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.bus.recv(timeout=0.05)
            except can.CanError as exc:  # transient: count and go on
                with self._lock:
                    self._counters.bus_errors += 1
                self.last_bus_error = exc
                time.sleep(0.001)
                continue
            except Exception as exc:  # the bus is gone: make every waiter see it
                with self._cond:
                    self._rx_error = exc
                    self._cond.notify_all()
                return
            if msg is not None:
                self._dispatch(msg, read=True)

    def _dispatch(self, msg: can.Message, read: bool = False) -> None:
        """Act on one frame (`read`: the receiver took it from the bus)."""
        now = time.perf_counter()
        with self._cond:
            self._act(msg, now, read)

    def _dispatch_all(self, msgs: list[can.Message]) -> None:
        """Act on a batch of frames read from the bus (a lockstep bus's answers), under one
        hold of the lock. A plain data frame with one of our modules' identifiers of a frame
        that answers SYNC goes straight to `_on_reading` (what `_act` would do with it, without
        the lookups: most of a cycle's frames are these)."""
        now = time.perf_counter()
        columns = self._rx_column
        with self._cond:
            for msg in msgs:
                hit = columns.get(msg.arbitration_id)
                if hit is None or msg.is_extended_id or msg.is_remote_frame or msg.is_fd \
                        or msg.is_error_frame:
                    self._act(msg, now, True)
                    continue
                self._count_frame(True)
                self._on_reading(hit[0], hit[1], bytes(msg.data), now)

    def _count_frame(self, read: bool) -> None:
        """With `_cond` held: one more frame received (`read`: taken from the bus)."""
        self._counters.frames_received += 1
        if read:
            self._reads += 1
            if self._settle_at is not None and self._reads >= self._settle_at:
                self._cond.notify_all()  # the last answer to this SYNC: done when handled

    def _act(self, msg: can.Message, now: float, read: bool) -> None:
        """With `_cond` held: one frame's effect on the group's state."""
        c = self._counters
        self._count_frame(read)
        if msg.is_error_frame:
            c.bus_errors += 1
            return
        hit = None if (msg.is_extended_id or msg.is_remote_frame or msg.is_fd) \
            else ID_TABLE[msg.arbitration_id & 0x7FF]
        if hit is None:
            c.invalid_frames += 1
            return
        spec, node = hit
        if spec.sender == "host":
            c.foreign_host_frames += 1
            return
        data = bytes(msg.data)
        if id(spec) in _CYCLE_FRAMES:
            hit = self._rx_column.get(msg.arbitration_id & 0x7FF)
            if hit is None:
                c.unexpected_frames += 1
            else:
                self._on_reading(hit[0], hit[1], data, now)
            return
        try:
            values = spec.decode(data)
        except InvalidFrame:
            c.invalid_frames += 1
            return
        if spec is HEARTBEAT:
            state = State(values["state"])
            self._heartbeats[node] = Heartbeat(
                node, state, FaultCode(values["fault"]), values["uptime_ms"],
                values["protocol_version"], now, state == State.BOOT)
            if state == State.BOOT and node in self._index:  # power-on registers: no IMU frames
                self._imu_divider[self._index[node]] = 0
            self._cond.notify_all()
        elif spec is FAULT:
            self._faults.append(FaultEvent(node, FaultCode(values["code"]), values["detail"],
                                           values["cycle"], State(values["state"]), now))
        elif spec is CONFIG_RSP:
            self._config_rsp[(node, values["register"])] = values
            self._cond.notify_all()
        elif spec is TELEMETRY:
            self._telemetry[node].update(values, time=now)
        elif spec is ID_RSP:
            self._id_rsp[values["serial"]] = {**values, "node": node}
            self._cond.notify_all()
        if node not in self._index:
            c.unexpected_frames += 1

    def _on_reading(self, slot: int, i: int, data: bytes, now: float) -> None:
        """A frame that answers SYNC (CYCLE_FRAMES[slot]: FEEDBACK, an IMU frame) from the
        module in column i."""
        c, rx = self._counters, self._rx
        if len(data) != rx.lengths[slot]:
            c.invalid_frames += 1
            return
        if not self._collecting or data[rx.cycle_at[slot]] != self._wire_cycle:
            if slot:
                c.stale_readings += 1
            else:
                c.stale_feedback += 1
            return
        if not rx.put(slot, i, data):
            c.duplicate_feedback += 1
            return
        self._rx_last_time = now
        if rx.complete:
            self._cond.notify_all()

    def _wait(self, done, deadline: float) -> bool:
        """With `_cond` held: wait until `done()`, the deadline or a receive failure; returns
        whether `done()` came true."""
        while not done():
            remaining = deadline - time.perf_counter()
            if remaining <= 0 or self._rx_error is not None:
                return False
            self._cond.wait(remaining)
        return True

    def _check_alive(self) -> None:
        if self._rx_error is not None:
            raise DriverError(f"bus receive failed: {self._rx_error!r}") from self._rx_error
        if self._stop.is_set():
            raise DriverError("group is closed")

    def _send(self, arbitration_id: int, data: bytes, strict: bool = True) -> bool:
        return self._send_frames([(arbitration_id, data)], strict)

    def _send_frames(self, frames: list[tuple[int, bytes]], strict: bool = True) -> bool:
        """Send frames in order under one lock (in one write, on a bus with `send_all`). A
        failure is counted; with `strict` it raises DriverError, otherwise the rest are still
        sent and False is returned (a batch fails as a whole)."""
        sent, failed, error = 0, 0, None
        with self._send_lock:
            if self._send_batch is not None and len(frames) > 1:
                try:
                    self._send_batch([can.Message(arbitration_id=a, data=d, is_extended_id=False)
                                      for a, d in frames])
                    sent, frames = len(frames), ()
                except can.CanError as exc:  # none of them is known to have gone
                    self.last_bus_error = error = exc
                    failed, frames, raise_id = len(frames), (), frames[0][0]
            for arbitration_id, data in frames:
                try:
                    self.bus.send(can.Message(arbitration_id=arbitration_id, data=data,
                                              is_extended_id=False), timeout=0.01)
                    sent += 1
                except can.CanError as exc:
                    self.last_bus_error = error = exc
                    failed += 1
                    if strict:
                        raise_id = arbitration_id
                        break
        with self._lock:
            self._counters.frames_sent += sent
            self._counters.bus_errors += failed
        if self._synchronous:  # the answers are in already: act on them here, as one batch
            answers = self.bus.take_answers()
            if answers:
                self._dispatch_all(answers)
        if error is not None and strict:
            raise DriverError(f"send of 0x{raise_id:03X} failed: {error}") from error
        return error is None
