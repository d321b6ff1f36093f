"""The firmware's per-SYNC arithmetic, compiled (sim/module/_firmware.c, whose states,
status bits and FEEDBACK layout come from the frame table's generated header,
sea_modules/sea_protocol.h), for `sim.module.firmware`.

At every SYNC each module supervises itself, answers FEEDBACK and applies its setpoint. In
numpy that is some sixty calls on arrays of 18, about 150 us a SYNC on this project's machine
(BENCHMARKS.md, issue 15), as much as the physics. The compiled kernel does the same operations
in the same order for all modules in three calls, with the same bits (tests/
test_firmware_kernel.py). Each function here returns None where the kernel cannot answer (not
built, switched off with SEA_SIM_NUMPY=1, an array of another dtype than the firmware keeps, a
trip, a NaN), and the numpy path in sim/module/supervision.py, sim/module/reporting.py and
sim/module/firmware.py
then does the work, as it does everything that is not the common case: a trip, its FAULT
frames and state changes, a NaN's error.
"""

from __future__ import annotations

import numpy as np

from sea_modules.protocol import FEEDBACK

from .. import compiled

try:
    from . import _firmware
except ImportError:  # no C compiler at install: the numpy path does it all
    _firmware = None

_F64, _I64, _BOOL = np.dtype(np.float64), np.dtype(np.int64), np.dtype(np.bool_)


def available() -> bool:
    """Whether the compiled kernel is built and not switched off (sim.compiled)."""
    return _firmware is not None and compiled.wanted()


def _sensors_fit(sensors) -> bool:
    return (sensors.output_angle.dtype == _F64 and sensors.motor_angle.dtype == _F64
            and sensors.motor_temperature.dtype == _F64 and sensors.torque_saturated.dtype == _BOOL
            and sensors.output_angle.flags.c_contiguous and sensors.motor_angle.flags.c_contiguous
            and sensors.motor_temperature.flags.c_contiguous
            and sensors.torque_saturated.flags.c_contiguous)


class FirmwareKernel:
    """The kernel bound to one ModuleFirmware's arrays (state, config, ...), which the
    firmware only ever writes in place."""

    def __init__(self, fw) -> None:
        self.fw = fw
        self.on = available() and fw.state.dtype == _I64 and fw.cycle.dtype == _I64

    def quiet(self, sensors, now: float) -> bool:
        """True: supervision finds nothing to trip (Supervision.check's False), and the output
        reading is kept for the next stuck-encoder check. False: run check() (nothing done)."""
        fw, c = self.fw, self.fw.config
        if not (self.on and _sensors_fit(sensors) and fw._enc_output.dtype == _F64):
            return False
        return _firmware.quiet(fw.state, fw.last_setpoint, c["watchdog_ms"], fw._enc_output,
                               sensors.output_angle, sensors.motor_angle, c["torque_limit"],
                               c["spring_k"], sensors.motor_temperature, float(now))

    def feedback(self, sensors) -> bytes | None:
        """Every module's FEEDBACK payload, laid end to end; None: encode it in numpy."""
        if not (self.on and _sensors_fit(sensors)):
            return None
        fw = self.fw
        payload = bytearray(FEEDBACK.length * fw.n)
        if not _firmware.feedback(payload, sensors.output_angle, sensors.motor_angle,
                                  fw.config["spring_k"], fw.state, fw.safe_watchdog, fw.limited,
                                  sensors.torque_saturated, fw.fresh_setpoint, fw.cycle):
            return None
        return bytes(payload)

    def apply(self):
        """(limited, motor target, servo mode, velocity feed-forward) of ModuleFirmware._apply;
        None: compute them in numpy."""
        if not self.on:
            return None
        fw, c, n = self.fw, self.fw.config, self.fw.n
        limited, target = np.empty(n, dtype=bool), np.empty(n)
        mode, vff = np.empty(n, dtype=np.int64), np.empty(n)
        _firmware.apply(fw.state, fw.setpoint, c["position_min"], c["position_max"], fw.torque_ff,
                        c["spring_k"], fw.hold, fw.velocity_ff, c["safe_mode"], limited, target,
                        mode, vff)
        return limited, target, mode, vff
