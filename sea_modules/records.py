"""What the driver hands back: feedback of one cycle, heartbeats, faults, discovery, counters."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .protocol import FaultCode, State, Status


@dataclass(frozen=True)
class Feedback:
    """One control cycle's feedback, one entry per module in the group's node order.

    Values of modules whose feedback did not arrive (or was stale or invalid) hold their last
    good value and have `fresh` False.
    """

    cycle: int  # host cycle count; the wire carries cycle & 0xFF
    timestamp: float  # time.perf_counter() when SYNC was sent
    latency: float  # seconds from SYNC to the last feedback frame (or to the deadline)
    position: np.ndarray  # output position, rad
    deflection: np.ndarray  # spring deflection (motor minus output), rad
    motor_position: np.ndarray  # motor-side angle = position + deflection, rad
    torque: np.ndarray  # spring torque, N m
    status: np.ndarray  # uint8 status bits (protocol.Status)
    fresh: np.ndarray  # bool: feedback of this cycle arrived and was valid

    def has(self, bit: Status) -> np.ndarray:
        """Bool mask of modules whose status has `bit` set."""
        return (self.status & int(bit)) != 0

    @property
    def all_fresh(self) -> bool:
        return bool(self.fresh.all())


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
    missing_feedback: np.ndarray = field(default=None)  # per module, total
    consecutive_missing: np.ndarray = field(default=None)  # per module, current run

    def __post_init__(self) -> None:
        if self.missing_feedback is None:
            self.missing_feedback = np.zeros(self.n, dtype=np.int64)
        if self.consecutive_missing is None:
            self.consecutive_missing = np.zeros(self.n, dtype=np.int64)

    def copy(self) -> "Counters":
        c = Counters(**{k: v for k, v in self.__dict__.items()})
        c.missing_feedback = self.missing_feedback.copy()
        c.consecutive_missing = self.consecutive_missing.copy()
        return c

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["missing_feedback"] = self.missing_feedback.tolist()
        d["consecutive_missing"] = self.consecutive_missing.tolist()
        return d
