"""Configuration registers, read and written with CONFIG_REQ / CONFIG_RSP.

Each register's 4-byte value is fixed point with its own scale; the raw limits are the values a
module accepts (a write outside them is refused with OUT_OF_RANGE). `default` is the power-on
value a module starts with (and returns to after NMT reset). `since` is the minor version that
added it: a v1.0 module answers a v1.1 register with UNKNOWN_REGISTER.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .constants import PROTOCOL_MINOR, PROTOCOL_VERSION, SafeMode, Sensor
from .layout import Field


@dataclass(frozen=True)
class Register:
    address: int
    field: Field
    writable: bool
    default: float
    since: int = 0  # the protocol's minor version that added it

    @property
    def name(self) -> str:
        return self.field.name

    def quantise(self, value: float) -> float:
        """The value a module will actually hold after a write of `value` (saturation aside)."""
        return self.field.to_physical(self.field.to_raw(value))

    def check(self, value: float) -> None:
        """Raise ValueError (naming the register) if a module would refuse `value`."""
        f = self.field
        if f.choices is not None:
            if value not in f.choices:
                raise ValueError(f"{f.name}: {value!r} is not one of {dict(f.choices)}")
            return
        raw = value / f.scale
        if not (f.lo - 0.5 <= raw <= f.hi + 0.5):
            raise ValueError(f"{f.name}: {value!r} outside {f.minimum:g}..{f.maximum:g} {f.unit}")


def _reg(address: int, name: str, type_: str, scale: float, unit: str, lo: float, hi: float,
         default: float, writable: bool = True, comment: str = "", choices=None,
         since: int = 0) -> Register:
    return Register(
        address,
        Field(name, type_, scale, unit, comment, raw_min=round(lo / scale),
              raw_max=round(hi / scale), choices=choices),
        writable,
        default,
        since,
    )


U32 = 0xFFFFFFFF
REGISTERS: tuple[Register, ...] = (
    _reg(0x0001, "serial_number", "u32", 1, "", 0, U32, 0, False, "unique module serial"),
    _reg(0x0002, "firmware_version", "u32", 1, "", 0, U32, 0x010000, False,
         "major << 16 | minor << 8 | patch"),
    _reg(0x0003, "protocol_version", "u32", 1, "", 0, 255, PROTOCOL_VERSION, False),
    _reg(0x0004, "clock", "u32", 1, "", 0, 1, 0, False,
         "0 own clock (hardware: the host keeps the rate), 1 lockstep (a simulator that steps "
         "one control period per SYNC: the host waits for feedback)",
         choices={0: "OWN", 1: "LOCKSTEP"}),
    _reg(0x0005, "protocol_minor", "u32", 1, "", 0, 255, PROTOCOL_MINOR, False,
         "the minor version: 1 for v1.1 (a v1.0 module does not know this register)", since=1),
    _reg(0x0006, "sensors", "u32", 1, "", 0, 255, int(Sensor.IMU), False,
         "the optional sensors fitted, bits (constants.Sensor): 1 IMU", since=1),
    _reg(0x0010, "spring_k", "i32", 1e-3, "N.m/rad", 0.1, 1000.0, 20.0,
         comment="series spring stiffness used for torque = k x deflection"),
    _reg(0x0011, "watchdog_ms", "u32", 1, "ms", 5, 10000, 50,
         comment="SAFE when no valid setpoint arrives for this long"),
    _reg(0x0012, "position_min", "i32", 1e-6, "rad", -2 * math.pi, 2 * math.pi, -math.pi / 2),
    _reg(0x0013, "position_max", "i32", 1e-6, "rad", -2 * math.pi, 2 * math.pi, math.pi / 2),
    _reg(0x0014, "torque_limit", "i32", 1e-3, "N.m", 0.0, 32.767, 7.0,
         comment="motor torque limit (spring torque the motor can hold)"),
    _reg(0x0015, "speed_limit", "i32", 1e-3, "rad/s", 0.0, 100.0, 6.0),
    _reg(0x0016, "safe_mode", "u32", 1, "", 0, 1, int(SafeMode.DAMPED_HOLD),
         choices={int(m): m.name for m in SafeMode}, comment="0 damped hold, 1 limp"),
    _reg(0x0017, "telemetry_divider", "u32", 1, "", 0, 255, 0,
         comment="send one TELEMETRY page every N SYNCs (0 = off)"),
    _reg(0x0018, "heartbeat_ms", "u32", 1, "ms", 10, 10000, 100),
    _reg(0x0019, "imu_divider", "u32", 1, "", 0, 255, 0,
         comment="send IMU_GYRO and IMU_ACCEL at every SYNC whose cycle is a multiple of N (0 = "
                 "off; a module without an IMU holds 0 and refuses others as out of range)",
         since=1),
    _reg(0x0020, "frames_received", "u32", 1, "", 0, U32, 0, False, "frames this module accepted"),
    _reg(0x0021, "frames_invalid", "u32", 1, "", 0, U32, 0, False,
         "frames addressed to this module and dropped (length, id, range)"),
    _reg(0x0022, "watchdog_trips", "u32", 1, "", 0, U32, 0, False),
    _reg(0x0023, "commands_refused", "u32", 1, "", 0, U32, 0, False,
         "NMT commands not allowed in the current state"),
)

BY_NAME: dict[str, Register] = {r.name: r for r in REGISTERS}
BY_ADDRESS: dict[int, Register] = {r.address: r for r in REGISTERS}


def register(key: str | int | Register) -> Register:
    """Look a register up by name, address or itself; KeyError names what was asked for."""
    if isinstance(key, Register):
        return key
    table = BY_ADDRESS if isinstance(key, int) else BY_NAME
    try:
        return table[key]
    except KeyError:
        raise KeyError(f"unknown register {key!r}; known: {', '.join(BY_NAME)}") from None
