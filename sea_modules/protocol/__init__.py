"""Protocol v1.1: the frame table and its per-cycle readings, their codecs, the registers and
the fixed numbers."""

from .constants import (
    GROUP_SIZE, MAX_NODE, PROTOCOL_MINOR, PROTOCOL_VERSION, ConfigOp, ConfigStatus, FaultCode,
    ImuStatus, Nmt, SafeMode, Sensor, State, Status, TelemetryPage,
)
from .frames import (
    CONFIG_REQ, CONFIG_RSP, CYCLE_FRAMES, FAULT, FEEDBACK, FRAMES, GROUP_POS, HEARTBEAT,
    ID_ASSIGN, ID_RSP, IMU_ACCEL, IMU_GYRO, NMT, POS_CMD, READINGS, SYNC, TELEMETRY, classify,
    group_nodes,
)
from .layout import Field, FrameSpec, InvalidFrame, Mux
from .reading import Reading
from .lockstep import LockstepBus
from .registers import REGISTERS, Register, register

__all__ = [
    "CONFIG_REQ", "CONFIG_RSP", "CYCLE_FRAMES", "FAULT", "FEEDBACK", "FRAMES", "GROUP_POS",
    "GROUP_SIZE", "HEARTBEAT", "ID_ASSIGN", "ID_RSP", "IMU_ACCEL", "IMU_GYRO", "MAX_NODE", "NMT",
    "POS_CMD", "PROTOCOL_MINOR", "PROTOCOL_VERSION", "READINGS", "REGISTERS", "SYNC",
    "TELEMETRY", "ConfigOp", "ConfigStatus", "FaultCode", "Field", "FrameSpec", "ImuStatus",
    "InvalidFrame", "LockstepBus", "Mux", "Nmt", "Reading", "Register", "SafeMode", "Sensor",
    "State", "Status", "TelemetryPage", "classify", "group_nodes", "register",
]
