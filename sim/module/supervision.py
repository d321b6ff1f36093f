"""What a module watches on its own (part of `sim.module.firmware.ModuleFirmware`): the setpoint
watchdog, a stuck output encoder, its winding's temperature, and its CAN controller going
bus-off. Each trips the module to SAFE or FAULT and tells the host with a FAULT frame."""

from __future__ import annotations

import numpy as np

from sea_modules.protocol import FaultCode, State

from .signals import Sensors

OVER_TEMPERATURE_C = 80.0
# The spring cannot be wound further than the motor can push: |deflection| <= torque_limit /
# spring_k, plus a margin for dynamics. An output reading that stands still while the apparent
# deflection is beyond PLAUSIBLE times that is a stuck encoder. A joint held against an obstacle
# also reads still, but its deflection stays within the bound, so it does not trip.
PLAUSIBLE = 1.5
U32_MAX = 0xFFFFFFFF  # FAULT's detail field


class Supervision:
    """Mixed into ModuleFirmware: uses its state arrays, `_set_state`, `_fault_frame`,
    `_heartbeat` and `sense`."""

    def check(self, now: float, wall: float, sensors: Sensors | None = None) -> bool:
        """Watchdog, encoder and over-temperature supervision (at every SYNC, and from `tick`).
        Returns True if a module changed state."""
        sensors = sensors or self.sense()
        if self._kernel.quiet(sensors, now):  # the common case, compiled: nothing trips
            return False
        enabled = self.state == int(State.ENABLED)
        idle = now - self.last_setpoint
        expired = enabled & (idle * 1000.0 > self.config["watchdog_ms"] + 1e-9)
        if expired.any():
            self.watchdog_trips[expired] += 1
            self._set_state(expired, State.SAFE, now, wall)
            self.safe_watchdog[expired] = True
            self.fault[expired] = int(FaultCode.WATCHDOG)
            for i in np.flatnonzero(expired):
                self._fault_frame(i, FaultCode.WATCHDOG, int(idle[i] * 1000))
        stuck = self._stuck_encoders(sensors)
        if stuck is not None:
            self._trip(stuck, FaultCode.ENCODER, now, wall,  # detail: deflection in urad
                       np.abs(sensors.motor_angle - sensors.output_angle) * 1e6)
        temperature = sensors.motor_temperature
        hot = temperature > OVER_TEMPERATURE_C
        if hot.any():
            hot &= (self.state != int(State.FAULT)) & (self.state != int(State.ESTOP))
        if hot.any():
            self._trip(hot, FaultCode.OVER_TEMPERATURE, now, wall, temperature * 100)
        return bool(expired.any() or stuck is not None or hot.any())

    def _trip(self, mask: np.ndarray, code: FaultCode, now: float, wall: float,
              detail: np.ndarray) -> None:
        """FAULT (limp) with `code`, and a FAULT frame from each module. The detail saturates
        at FAULT's u32 (an infinite reading says "beyond range", and is no crash)."""
        self._set_state(mask, State.FAULT, now, wall)
        self.fault[mask] = int(code)
        detail = np.where(np.isnan(detail), U32_MAX, np.minimum(np.maximum(detail, 0), U32_MAX))
        for i in np.flatnonzero(mask):
            self._fault_frame(i, code, int(detail[i]))

    def _stuck_encoders(self, sensors: Sensors) -> np.ndarray | None:
        """Modules driving their motor whose output reading has not changed since the last
        sample while the deflection it implies is beyond what the motor can wind the spring to
        (PLAUSIBLE x torque_limit / spring_k); None when there is none."""
        still = sensors.output_angle == self._enc_output
        self._enc_output = sensors.output_angle.copy()
        if not still.any():  # every reading moved: nothing is stuck (the usual case)
            return None
        driving = (self.state == int(State.ENABLED)) | (self.state == int(State.SAFE))
        bound = PLAUSIBLE * self.config["torque_limit"] / self.config["spring_k"]
        stuck = driving & still & (np.abs(sensors.motor_angle - sensors.output_angle) > bound)
        return stuck if stuck.any() else None

    def bus_off(self, mask: np.ndarray, going_off: bool, seconds: float, now: float,
                wall: float) -> None:
        """The CAN controller of the masked modules goes bus-off (`going_off`) or is back on
        the bus after `seconds`. A module off the bus cannot be commanded, so it goes FAULT
        (BUS_OFF, limp) at once; back on, it tells the host with a FAULT frame and a heartbeat,
        and stays FAULT until cleared."""
        if going_off:
            self._trip(mask & (self.state != int(State.ESTOP)), FaultCode.BUS_OFF, now, wall,
                       np.zeros(self.n))
            return
        for i in np.flatnonzero(mask):
            self._fault_frame(i, FaultCode.BUS_OFF, int(seconds * 1000))
            self._heartbeat(i, now)
