"""What the driver hands back: feedback of one cycle, heartbeats, faults, discovery, what each
module has, counters."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .protocol import FaultCode, Sensor, State, Status


@dataclass(frozen=True)
class Feedback:
    """One control cycle's readings, one row per module in the group's node order, by the
    frame table's names (`sea_modules.protocol.READINGS`): `fb["position"]`, `fb["gyro"]`
    (n, 3), ... `received[name]` says which modules' values came fresh this cycle; the others
    hold their last good value (zeros before the first). The mandatory FEEDBACK readings are
    attributes too.
    """

    cycle: int  # host cycle count; the wire carries cycle & 0xFF
    timestamp: float  # time.perf_counter() when SYNC was sent
    latency: float  # seconds from SYNC to the last expected frame (or to the deadline)
    values: Mapping[str, np.ndarray]
    received: Mapping[str, np.ndarray]  # bool per module: this cycle's, and valid
    expected: Mapping[str, np.ndarray] = None  # bool per module: due this cycle (the optional
    #   readings' frames by the modules' dividers; every module's FEEDBACK)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]

    @property
    def position(self) -> np.ndarray:  # output position, rad
        return self.values["position"]

    @property
    def deflection(self) -> np.ndarray:  # spring deflection (motor minus output), rad
        return self.values["deflection"]

    @property
    def motor_position(self) -> np.ndarray:  # motor-side angle = position + deflection, rad
        return self.values["position"] + self.values["deflection"]

    @property
    def torque(self) -> np.ndarray:  # spring torque, N m
        return self.values["torque"]

    @property
    def status(self) -> np.ndarray:  # uint8 status bits (protocol.Status)
        return self.values["status"]

    @property
    def fresh(self) -> np.ndarray:  # bool: FEEDBACK of this cycle arrived and was valid
        return self.received["position"]

    def has(self, bit: Status) -> np.ndarray:
        """Bool mask of modules whose status has `bit` set."""
        return (self.status & int(bit)) != 0

    @property
    def all_fresh(self) -> bool:
        return bool(self.fresh.all())


@dataclass(frozen=True)
class Capabilities:
    """What a module says it is (v1.1 registers): its protocol's minor version (0: v1.0, which
    does not know the registers) and the optional sensors fitted."""

    minor: int
    sensors: Sensor

    @property
    def imu(self) -> bool:
        return bool(self.sensors & Sensor.IMU)

    def lacks(self) -> str | None:
        """Why it has no IMU, or None when it has one."""
        if self.imu:
            return None
        return "protocol v1.0" if self.minor == 0 else "none fitted"


@dataclass(frozen=True)
class Heartbeat:
    node: int
    state: State
    fault: FaultCode
    uptime_ms: int
    protocol_version: int
    time: float  # perf_counter on receipt
    boot: bool  # the boot-up frame (state BOOT)


@dataclass(frozen=True)
class FaultEvent:
    node: int
    code: FaultCode
    detail: int
    cycle: int
    state: State
    time: float


@dataclass(frozen=True)
class Discovery:
    """Which modules answered within the discovery window."""

    expected: tuple[int, ...]
    found: dict[int, Heartbeat]
    missing: tuple[int, ...]
    unexpected: tuple[int, ...]
    incompatible: tuple[int, ...]  # answered with another protocol version

    @property
    def ok(self) -> bool:
        return not (self.missing or self.unexpected or self.incompatible)

    def describe(self) -> str:
        parts = [f"{len(self.found)} module(s) answered"]
        if self.missing:
            parts.append(f"missing nodes {list(self.missing)}")
        if self.unexpected:
            parts.append(f"unexpected nodes {list(self.unexpected)}")
        if self.incompatible:
            parts.append(f"other protocol version on nodes {list(self.incompatible)}")
        return "; ".join(parts)


@dataclass
class Counters:
    """Host-side counts since the group was opened."""

    n: int
    cycles: int = 0
    frames_sent: int = 0
    frames_received: int = 0
    invalid_frames: int = 0  # wrong length, unknown id, out-of-range value
    bus_errors: int = 0  # send failures and error frames
    stale_feedback: int = 0  # FEEDBACK whose cycle echo is not the current cycle
    duplicate_feedback: int = 0
    unexpected_frames: int = 0  # from nodes outside the group
    foreign_host_frames: int = 0  # host-to-module frames sent by someone else
    config_retries: int = 0  # CONFIG_REQs sent again after their answer did not come
    stale_readings: int = 0  # IMU frames whose cycle echo is not the current cycle
    missing_feedback: np.ndarray = field(default=None)  # per module, total
    consecutive_missing: np.ndarray = field(default=None)  # per module, current run
    missing_imu: np.ndarray = field(default=None)  # per module: cycles with an IMU frame due
    #   and not in (while the module was still expected to send them)

    _ARRAYS = ("missing_feedback", "consecutive_missing", "missing_imu")

    def __post_init__(self) -> None:
        for name in self._ARRAYS:
            if getattr(self, name) is None:
                setattr(self, name, np.zeros(self.n, dtype=np.int64))

    def copy(self) -> "Counters":
        c = Counters(**{k: v for k, v in self.__dict__.items()})
        for name in self._ARRAYS:
            setattr(c, name, getattr(self, name).copy())
        return c

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        for name in self._ARRAYS:
            d[name] = getattr(self, name).tolist()
        return d
