"""What a module tells the host after a SYNC (part of `sim.module.firmware.ModuleFirmware`): its
status bits, the FEEDBACK frame (one numpy pass encodes every module's), the multiplexed
TELEMETRY pages, and the IMU frames (v1.1) of the modules whose imu_divider says so."""

from __future__ import annotations

import numpy as np

from sea_modules.protocol import (
    FEEDBACK, IMU_ACCEL, IMU_GYRO, READINGS, TELEMETRY, State, Status, TelemetryPage,
)

_VALUES = ("position", "deflection", "torque")  # consecutive int16 fields, one pass
# the IMU frames and the fields of their vector reading (READINGS), in the order they are sent
_IMU = [(spec, next(r.fields for r in READINGS if r.frame is spec and r.axes == "module"))
        for spec in (IMU_GYRO, IMU_ACCEL)]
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

    def _send_imu(self, heard: np.ndarray, cycle: int, now: float) -> None:
        """IMU_GYRO, then IMU_ACCEL, from each module that heard this SYNC and whose
        imu_divider divides its cycle (the modules' IMU errors: sim.module.imu; a dead or
        stuck part: sim.module.faults)."""
        div = self.config["imu_divider"]
        if not np.count_nonzero(div):
            return
        due = heard & self.has_imu & (div > 0) & (cycle % np.maximum(div, 1).astype(int) == 0)
        if not due.any():
            return
        gyro, accel = self.imu.sample(self.backend.inertial(), due, now)
        if self.faults is not None:
            gyro, accel, due = self.faults.imu(gyro, accel, due)
        rows = np.flatnonzero(due)
        rec = imu_records(np.stack([gyro[rows], accel[rows]]), cycle)
        payload, nodes = rec.tobytes(), self.nodes[rows].tolist()
        k = len(rows)
        self.send_all([(base | node, payload[8 * (j * k + m):8 * (j * k + m + 1)])
                       for j, base in enumerate(_IMU_IDS) for m, node in enumerate(nodes)])


# The IMU frames' layout, read from the table: three int16 axes, the saturated bits, the cycle
_IMU_IDS = [spec.base_id for spec, _ in _IMU]
_IMU_SCALES = np.array([[spec.field(f).scale for f in fields] for spec, fields in _IMU])
_IMU_HI = np.array([[spec.field(f).hi for f in fields] for spec, fields in _IMU])
_IMU_DTYPE = np.dtype([("axes", "<i2", (3,)), ("saturated", "u1"), ("cycle", "u1")])
if any([f.name for f in spec.fields] != list(fields) + ["saturated", "cycle"]
       or spec.dtype.itemsize != _IMU_DTYPE.itemsize for spec, fields in _IMU):
    raise ImportError("the IMU frames are not three int16 axes, their saturated bits and the "
                      "cycle: imu_records encodes that layout")


def imu_records(values: np.ndarray, cycle: int) -> np.ndarray:
    """(2, k, 3) gyro and accelerometer readings -> (2, k) IMU_GYRO and IMU_ACCEL records, at
    the table's resolution: Field.to_raw's rounding (half to even) and saturation, the axes that
    saturated flagged (ImuStatus), the cycle echoed."""
    raw = np.minimum(np.maximum(np.rint(values / _IMU_SCALES[:, None, :]), -_IMU_HI[:, None, :]),
                     _IMU_HI[:, None, :])
    rec = np.empty(values.shape[:2], dtype=_IMU_DTYPE)
    rec["axes"] = raw
    rec["saturated"] = (np.abs(raw) >= _IMU_HI[:, None, :]) @ np.array([1, 2, 4])
    rec["cycle"] = cycle
    return rec
