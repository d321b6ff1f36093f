"""What a module tells the host after a SYNC (part of `sim.module.firmware.ModuleFirmware`): its
status bits, the FEEDBACK frame (one numpy pass encodes every module's) and the multiplexed
TELEMETRY pages."""

from __future__ import annotations

import numpy as np

from sea_modules.protocol import FEEDBACK, TELEMETRY, State, Status, TelemetryPage

_VALUES = ("position", "deflection", "torque")  # consecutive int16 fields, one pass
# the status bits that follow from the state alone, by state
_STATE_BITS = np.zeros(max(State) + 1, dtype=np.int64)
_STATE_BITS[int(State.ENABLED)] = int(Status.ENABLED)
_STATE_BITS[int(State.FAULT)] = int(Status.FAULT)
_STATE_BITS[int(State.ESTOP)] = int(Status.ESTOP)


class Reporting:
    """Mixed into ModuleFirmware: uses its state arrays, `config`, `nodes` and `send`."""

    def status_bits(self, sensors) -> np.ndarray:
        """ENABLED, FAULT and ESTOP from the state; WATCHDOG (a SAFE that the watchdog caused),
        LIMIT (the setpoint clipped, or the torque limit met while ENABLED) and STALE."""
        st = self.state
        bits = _STATE_BITS[st]
        bits |= self.safe_watchdog * int(Status.WATCHDOG)
        bits |= (self.limited | (sensors.torque_saturated & (st == int(State.ENABLED)))) \
            * int(Status.LIMIT)
        bits |= ~self.fresh_setpoint * int(Status.STALE)
        return bits

    def _send_feedback(self, sensors, heard: np.ndarray) -> None:
        payload = self._kernel.feedback(sensors) or self._feedback_payload(sensors)
        ids = self._feedback_ids
        self.send_all([(ids[i], payload[8 * i:8 * i + 8]) for i in (
            range(self.n) if heard is self._everyone else np.flatnonzero(heard).tolist())])

    def _feedback_payload(self, sensors) -> bytes:
        """Every module's FEEDBACK payload, laid end to end, in numpy (the compiled kernel's
        reference, sim.module.firmware_kernel)."""
        deflection = sensors.motor_angle - sensors.output_angle
        values = np.array([sensors.output_angle, deflection, self.config["spring_k"] * deflection])
        rec = np.empty(self.n, dtype=FEEDBACK.dtype)
        FEEDBACK.put_physical_batch(rec, _VALUES, values.T)
        rec["status"] = self.status_bits(sensors)
        rec["cycle"] = self.cycle
        return rec.tobytes()

    def _send_telemetry(self, sensors, heard: np.ndarray) -> None:
        div = self.config["telemetry_divider"]
        if not np.count_nonzero(div):  # count_nonzero: a quarter of .any()'s cost here
            return
        due = heard & (div > 0) & (self.syncs % np.maximum(div, 1) == 0)
        for i in np.flatnonzero(due):
            page = TelemetryPage(int(self.syncs[i] // div[i]) % len(TelemetryPage))
            values = {
                TelemetryPage.VELOCITY: dict(output_velocity=sensors.output_velocity[i],
                                             motor_velocity=sensors.motor_velocity[i]),
                TelemetryPage.MOTOR_ANGLE: dict(motor_angle=sensors.motor_angle[i]),
                TelemetryPage.TEMPERATURE: dict(motor_temperature=sensors.motor_temperature[i],
                                                board_temperature=sensors.board_temperature[i]),
                TelemetryPage.POWER: dict(voltage=sensors.voltage[i], current=sensors.current[i]),
            }[page]
            self.send(TELEMETRY.frame_id(int(self.nodes[i])),
                      TELEMETRY.encode(page=int(page), cycle=int(self.cycle[i]), **values))
