"""Numbers fixed by protocol v1.1 (docs/protocol.md): an outside tool depends on them."""

from __future__ import annotations

from enum import IntEnum, IntFlag

PROTOCOL_VERSION = 1  # the major version, in every HEARTBEAT: a host of any 1.x talks to it
PROTOCOL_MINOR = 1  # v1.1: the IMU frames and their registers; v1.0 modules refuse those
#   registers as unknown (docs/protocol.md, "Versions")
MAX_NODE = 127
GROUP_SIZE = 4


class Nmt(IntEnum):
    """NMT command byte."""

    ENABLE = 1
    DISABLE = 2  # limp
    ESTOP = 3  # latched
    CLEAR = 4  # clear faults / e-stop -> DISABLED
    RESET = 5


class State(IntEnum):
    """Module state, HEARTBEAT byte 0."""

    BOOT = 0
    DISABLED = 1
    ENABLED = 2
    SAFE = 3
    FAULT = 4
    ESTOP = 5


class Status(IntFlag):
    """FEEDBACK status bits."""

    ENABLED = 1 << 0
    FAULT = 1 << 1
    WATCHDOG = 1 << 2
    LIMIT = 1 << 3
    ESTOP = 1 << 4
    STALE = 1 << 5  # no new setpoint since the last SYNC


class FaultCode(IntEnum):
    """FAULT frame code (and the HEARTBEAT's active-fault field; 0 = none)."""

    NONE = 0
    WATCHDOG = 1  # no valid setpoint for watchdog_ms; detail = ms since the last one
    OVER_TEMPERATURE = 2  # detail = motor temperature in 0.01 degC
    SPRING_OVERLOAD = 3  # deflection beyond the spring's travel; detail = |deflection| in 1e-6 rad
    ENCODER = 4  # encoders disagree or stopped; detail = encoder index
    BUS_OFF = 5  # the module's CAN controller went bus-off; detail = error count
    ESTOP = 6  # e-stop latched by NMT; detail = 0


class ConfigOp(IntEnum):
    READ = 1
    WRITE = 2


class ConfigStatus(IntEnum):
    """CONFIG_RSP status byte."""

    OK = 0
    UNKNOWN_REGISTER = 1
    READ_ONLY = 2
    OUT_OF_RANGE = 3
    WRONG_STATE = 4  # writes are accepted only while DISABLED
    BAD_OP = 5


class SafeMode(IntEnum):
    """What SAFE does (register safe_mode)."""

    DAMPED_HOLD = 0
    LIMP = 1


class Sensor(IntFlag):
    """Register `sensors` (v1.1): the optional sensors a module has fitted."""

    IMU = 1 << 0  # a 3-axis gyro and a 3-axis accelerometer: IMU_GYRO and IMU_ACCEL frames


class ImuStatus(IntFlag):
    """IMU_GYRO and IMU_ACCEL status bits: which axes read at the end of their range."""

    X_SATURATED = 1 << 0
    Y_SATURATED = 1 << 1
    Z_SATURATED = 1 << 2


class TelemetryPage(IntEnum):
    VELOCITY = 0
    MOTOR_ANGLE = 1
    TEMPERATURE = 2
    POWER = 3
