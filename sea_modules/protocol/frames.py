"""The frame table of protocol v1.1: the one place that defines every frame and every
per-cycle reading (docs/protocol.md).

The struct/numpy codecs, the shipped DBC, `docs/protocol.md`'s tables, the simulated
firmware's C layout (sea_modules/sea_protocol.h) and everything that handles a cycle's
readings by name (READINGS: docs/observation.md) all come from here.
"""

from __future__ import annotations

import dataclasses

from .constants import (
    MAX_NODE, ConfigOp, ConfigStatus, FaultCode, ImuStatus, Nmt, State, TelemetryPage,
)
from .layout import TYPES, Field, FrameSpec, Mux, pad
from .reading import Reading
from .registers import REGISTERS

RAD4 = 1e-4  # GROUP_POS and FEEDBACK position resolution
# IMU resolutions: an MPU-6000's 16 bits at its +-2000 deg/s and +-8 g ranges, rounded (a
# module knocked against a peg turns at 16 rad/s for a period: the +-1000 deg/s range clips it)
GYRO_SCALE = 1e-3  # rad/s: +-32.8 rad/s (1877 deg/s)
ACCEL_SCALE = 2.5e-3  # m/s^2: +-81.9 m/s^2 (8.4 g)
U32_FULL = dict(raw_min=0, raw_max=0xFFFFFFFF)


def _names(enum) -> dict[int, str]:
    return {int(m): m.name for m in enum}


def _wire_value(field: Field) -> Field:
    """A register's value as carried in CONFIG frames: the type's full range, so a module can
    answer an out-of-range write with a status instead of dropping the frame."""
    tmin, tmax = TYPES[field.type][1:]
    return dataclasses.replace(field, raw_min=tmin, raw_max=tmax, choices=None)


_config_cases = {r.address: (_wire_value(r.field), pad(1)) for r in REGISTERS}
_config_default = (Field("value_raw", "u32", comment="value of an unknown register", **U32_FULL),
                   pad(1))
_register_field = Field("register", "u16", comment="register address (registers.py)",
                        raw_min=0, raw_max=0xFFFF)

NMT = FrameSpec(
    "NMT", 0x0, "host", "fixed",
    (Field("command", "u8", choices=_names(Nmt)),
     Field("node", "u8", comment="target node, 0 = all", raw_min=0, raw_max=MAX_NODE)),
    "network management: enable, disable (limp), e-stop (latched), clear, reset", length=2,
)
SYNC = FrameSpec(
    "SYNC", 0x1, "host", "fixed",
    (Field("cycle", "u8", comment="cycle counter, echoed in FEEDBACK"),),
    "every module samples its sensors, answers FEEDBACK, then applies its latched setpoint",
    length=1,
)
FAULT = FrameSpec(
    "FAULT", 0x1, "module", "node",
    (Field("code", "u16", choices=_names(FaultCode)),
     Field("detail", "u32", comment="code-specific detail", **U32_FULL),
     Field("cycle", "u8", comment="last SYNC cycle seen"),
     Field("state", "u8", comment="module state after the fault", choices=_names(State))),
    "sent once when a fault latches",
)
GROUP_POS = FrameSpec(
    "GROUP_POS", 0x2, "host", "group",
    tuple(Field(f"position_{k}", "i16", RAD4, "rad", f"setpoint of node 4g+{k + 1}",
                keep=-0x8000) for k in range(4)),
    "position setpoints for 4 modules; 0x8000 keeps the previous setpoint",
)
FEEDBACK = FrameSpec(
    "FEEDBACK", 0x3, "module", "node",
    (Field("position", "i16", RAD4, "rad", "output position"),
     Field("deflection", "i16", 2e-5, "rad", "spring deflection, motor minus output"),
     Field("torque", "i16", 1e-3, "N.m", "spring torque, k x deflection"),
     Field("status", "u8", comment="status bits (constants.Status)", raw_min=0, raw_max=0x3F),
     Field("cycle", "u8", comment="echo of the SYNC cycle")),
    "answer to SYNC",
)
POS_CMD = FrameSpec(
    "POS_CMD", 0x4, "host", "node",
    (Field("position", "i32", 1e-6, "rad", raw_min=-6_283_185, raw_max=6_283_185),
     Field("velocity_ff", "i16", 1e-3, "rad/s", "velocity feed-forward"),
     Field("torque_ff", "i16", 1e-3, "N.m", "torque feed-forward")),
    "full-resolution setpoint with feed-forward, for one module",
)


def _imu(name: str, function: int, scale: float, unit: str, what: str) -> FrameSpec:
    """An IMU frame of protocol v1.1: three axes of the module's own frame, which of them
    saturated, and the cycle echo (docs/protocol.md, "The IMU")."""
    return FrameSpec(
        name, function, "module", "node",
        tuple(Field(f"{name.split('_')[1].lower()}_{axis}", "i16", scale, unit,
                    f"{what} about the module's {axis} axis" if unit == "rad/s" else
                    f"{what} along the module's {axis} axis") for axis in "xyz")
        + (Field("saturated", "u8", comment="axes at the end of their range (ImuStatus)",
                 raw_min=0, raw_max=int(max(ImuStatus)) * 2 - 1),
           Field("cycle", "u8", comment="echo of the SYNC cycle")),
        f"since v1.1: {what}, the mean since the last sample, at SYNC, every imu_divider SYNCs "
        "(after FEEDBACK)",
    )


IMU_GYRO = _imu("IMU_GYRO", 0x6, GYRO_SCALE, "rad/s", "angular velocity")
IMU_ACCEL = _imu("IMU_ACCEL", 0x7, ACCEL_SCALE, "m/s^2",
                 "specific force (acceleration less gravity: +9.81 up at rest)")
_page = Field("page", "u8", choices=_names(TelemetryPage))
TELEMETRY = FrameSpec(
    "TELEMETRY", 0x5, "module", "node",
    (_page, Field("cycle", "u8", comment="last SYNC cycle seen")),
    "multiplexed pages, one page every telemetry_divider SYNCs",
    mux=Mux("page", {
        TelemetryPage.VELOCITY: (
            Field("output_velocity", "i16", 1e-3, "rad/s"),
            Field("motor_velocity", "i16", 1e-3, "rad/s"), pad(2)),
        TelemetryPage.MOTOR_ANGLE: (
            Field("motor_angle", "i32", 1e-6, "rad", "motor-side angle, full resolution"),
            pad(2)),
        TelemetryPage.TEMPERATURE: (
            Field("motor_temperature", "i16", 0.01, "degC"),
            Field("board_temperature", "i16", 0.01, "degC"), pad(2)),
        TelemetryPage.POWER: (
            Field("voltage", "u16", 1e-3, "V", raw_min=0, raw_max=0xFFFF),
            Field("current", "i16", 1e-3, "A"), pad(2)),
    }),
)
CONFIG_RSP = FrameSpec(
    "CONFIG_RSP", 0xB, "module", "node",
    (Field("status", "u8", choices=_names(ConfigStatus)), _register_field),
    "answer to CONFIG_REQ: status and the register's value after the request",
    mux=Mux("register", _config_cases, _config_default),
)
CONFIG_REQ = FrameSpec(
    "CONFIG_REQ", 0xC, "host", "node",
    (Field("op", "u8", choices=_names(ConfigOp)), _register_field),
    "read or write one configuration register (writes only while DISABLED)",
    mux=Mux("register", _config_cases, _config_default),
)
HEARTBEAT = FrameSpec(
    "HEARTBEAT", 0xE, "module", "node",
    (Field("state", "u8", choices=_names(State)),
     Field("fault", "u16", comment="active fault code, 0 = none", choices=_names(FaultCode)),
     Field("uptime_ms", "u32", unit="ms", **U32_FULL),
     Field("protocol_version", "u8")),
    "every heartbeat_ms and on every state change; the first after boot (state BOOT) is the "
    "boot-up frame",
)

ID_ASSIGN = FrameSpec(
    "ID_ASSIGN", 0xF, "host", "fixed",
    (Field("serial", "u32", comment="serial number of the module addressed", **U32_FULL),
     Field("node", "u8", comment="its new node id", raw_min=1, raw_max=MAX_NODE)),
    "give the module with this serial number a new node id (accepted only while DISABLED; "
    "kept across reboots)", length=5,
)
ID_RSP = FrameSpec(
    "ID_RSP", 0xF, "module", "node",
    (Field("status", "u8", choices=_names(ConfigStatus)),
     Field("serial", "u32", comment="the module's serial number", **U32_FULL),
     Field("previous", "u8", comment="its node id before the request", raw_min=1,
           raw_max=MAX_NODE)),
    "answer to ID_ASSIGN, sent from the node id the module has after it", length=6,
)

FRAMES: tuple[FrameSpec, ...] = (
    NMT, SYNC, FAULT, GROUP_POS, FEEDBACK, POS_CMD, TELEMETRY, IMU_GYRO, IMU_ACCEL, CONFIG_RSP,
    CONFIG_REQ, HEARTBEAT, ID_ASSIGN, ID_RSP,
)

# Every per-cycle reading, in the order a module sends the frames that carry them at a SYNC.
READINGS: tuple[Reading, ...] = (
    Reading("position", FEEDBACK, ("position",), "joint", comment="output angle"),
    Reading("deflection", FEEDBACK, ("deflection",), "joint",
            comment="spring deflection, motor minus output"),
    Reading("torque", FEEDBACK, ("torque",), "joint", comment="spring torque, k x deflection"),
    Reading("status", FEEDBACK, ("status",), "bits", comment="status bits (constants.Status)"),
    Reading("gyro", IMU_GYRO, ("gyro_x", "gyro_y", "gyro_z"), "module", True, "imu_divider",
            "angular velocity"),
    Reading("gyro_saturated", IMU_GYRO, ("saturated",), "bits", True, "imu_divider",
            "gyro axes at the end of their range"),
    Reading("accel", IMU_ACCEL, ("accel_x", "accel_y", "accel_z"), "module", True,
            "imu_divider", "specific force"),
    Reading("accel_saturated", IMU_ACCEL, ("saturated",), "bits", True, "imu_divider",
            "accelerometer axes at the end of their range"),
)
# the frames that carry them, each once, in that order: every one echoes the SYNC's cycle
CYCLE_FRAMES: tuple[FrameSpec, ...] = tuple(
    spec for k, spec in enumerate(r.frame for r in READINGS)
    if all(spec is not r.frame for r in READINGS[:k]))


def _build_id_table() -> list[tuple[FrameSpec, int] | None]:
    table: list[tuple[FrameSpec, int] | None] = [None] * 0x800
    for spec in FRAMES:
        addresses = {"fixed": [0], "node": range(1, 128), "group": range(32)}[spec.addressing]
        for a in addresses:
            table[spec.frame_id(a)] = (spec, a)
    return table


ID_TABLE = _build_id_table()


def classify(arbitration_id: int) -> tuple[FrameSpec, int] | None:
    """11-bit id -> (frame kind, node or group), or None for an id protocol v1 does not use."""
    if 0 <= arbitration_id < 0x800:
        return ID_TABLE[arbitration_id]
    return None


def group_nodes(group: int) -> range:
    """Nodes whose setpoints GROUP_POS `group` carries: 4g+1 .. 4g+4."""
    return range(4 * group + 1, 4 * group + 5)
