"""What a module tells the host after a SYNC (part of `sim.firmware.ModuleFirmware`): its
status bits, the FEEDBACK frame (one numpy pass encodes every module's) and the multiplexed
TELEMETRY pages."""

from __future__ import annotations

import numpy as np

from sea_modules.protocol import FEEDBACK, TELEMETRY, State, Status, TelemetryPage

_FB_FIELDS = {f.name: f for f in FEEDBACK.fields}


class Reporting:
    """Mixed into ModuleFirmware: uses its state arrays, `config`, `nodes` and `send`."""

    def status_bits(self, sensors) -> np.ndarray:
        st = self.state
        bits = np.where(st == int(State.ENABLED), int(Status.ENABLED), 0)
        bits |= np.where(st == int(State.FAULT), int(Status.FAULT), 0)
        bits |= np.where(self.safe_watchdog, int(Status.WATCHDOG), 0)
        bits |= np.where(self.limited | (sensors.torque_saturated & (st == int(State.ENABLED))),
                         int(Status.LIMIT), 0)
        bits |= np.where(st == int(State.ESTOP), int(Status.ESTOP), 0)
        bits |= np.where(~self.fresh_setpoint, int(Status.STALE), 0)
        return bits

    def _send_feedback(self, sensors, heard: np.ndarray) -> None:
        deflection = sensors.motor_angle - sensors.output_angle
        rec = np.empty(self.n, dtype=FEEDBACK.dtype)
        rec["position"] = _FB_FIELDS["position"].to_raw_array(sensors.output_angle)
        rec["deflection"] = _FB_FIELDS["deflection"].to_raw_array(deflection)
        rec["torque"] = _FB_FIELDS["torque"].to_raw_array(self.config["spring_k"] * deflection)
        rec["status"] = self.status_bits(sensors)
        rec["cycle"] = self.cycle
        payload = rec.tobytes()
        ids = (FEEDBACK.base_id | self.nodes).tolist()
        send = self.send
        for i in np.flatnonzero(heard).tolist():
            send(ids[i], payload[8 * i:8 * i + 8])

    def _send_telemetry(self, sensors, heard: np.ndarray) -> None:
        div = self.config["telemetry_divider"]
        if not div.any():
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
