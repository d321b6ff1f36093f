"""cannelloni's TCP stream format, version 1 (github.com/mguentner/cannelloni,
doc/tcp_protocol.md): the bytes both peers exchange.

After connecting, each peer sends the banner `CANNELLONIv1` (no terminator). Then frames follow
one another with no delimiter, big-endian:

    can_id  u32   the identifier with <linux/can.h>'s flags: EFF (extended), RTR, ERR
    len     u8    the payload length (a remote frame's DLC); CAN FD sets its top bit
    flags   u8    CAN FD only: BRS, ESI
    data          len bytes (0..8, or 0..64 for CAN FD); none for a remote frame

A stream has no way to find a frame's start again once a length is wrong, so a length out of
range is an error (`WireError`), not something to skip.
"""

from __future__ import annotations

import struct
import time

import can

BANNER = b"CANNELLONIv1"

EFF_FLAG = 0x80000000  # <linux/can.h> CAN_EFF_FLAG: a 29-bit identifier
RTR_FLAG = 0x40000000  # CAN_RTR_FLAG: a remote frame
ERR_FLAG = 0x20000000  # CAN_ERR_FLAG: an error frame
SFF_MASK = 0x000007FF
EFF_MASK = 0x1FFFFFFF
FD_LEN = 0x80  # len's top bit: a CAN FD frame, and a flags byte follows
BRS = 0x01  # <linux/can.h> CANFD_BRS: bit rate switch
ESI = 0x02  # CANFD_ESI: error state indicator
FD_LENGTHS = frozenset((0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64))

_HEAD = struct.Struct(">IB")


class WireError(ValueError):
    """Bytes that are not cannelloni v1: the connection cannot be read further. `frames` are
    the whole frames before the bad bytes, and `used` their length."""

    def __init__(self, message: str, frames: list | None = None, used: int = 0) -> None:
        super().__init__(message)
        self.frames = frames or []
        self.used = used


def encode(msg: can.Message) -> bytes:
    """One frame's bytes. ValueError for a frame the format cannot carry."""
    ident = msg.arbitration_id
    if msg.is_extended_id:
        if not 0 <= ident <= EFF_MASK:
            raise ValueError(f"extended identifier 0x{ident:X} is beyond 29 bits")
        ident |= EFF_FLAG
    elif not 0 <= ident <= SFF_MASK:
        raise ValueError(f"standard identifier 0x{ident:X} is beyond 11 bits")
    if msg.is_error_frame:
        ident |= ERR_FLAG
    if msg.is_remote_frame:
        if msg.is_fd:
            raise ValueError("CAN FD has no remote frames")
        if not 0 <= msg.dlc <= 8:
            raise ValueError(f"remote frame DLC {msg.dlc} is beyond 8")
        return _HEAD.pack(ident | RTR_FLAG, msg.dlc)
    data = bytes(msg.data)
    n = len(data)
    if msg.is_fd:
        if n not in FD_LENGTHS:
            raise ValueError(f"a CAN FD payload is one of {sorted(FD_LENGTHS)} bytes, not {n}")
        flags = (BRS if msg.bitrate_switch else 0) | (ESI if msg.error_state_indicator else 0)
        return _HEAD.pack(ident, n | FD_LEN) + bytes((flags,)) + data
    if n > 8:
        raise ValueError(f"a classic CAN payload is at most 8 bytes, not {n}")
    return _HEAD.pack(ident, n) + data


def decode(buf: bytes | bytearray | memoryview, timestamp: float | None = None,
           channel: str | None = None) -> tuple[list[can.Message], int]:
    """The whole frames in buf, and the offset after the last of them (a frame cut at
    the end waits for the rest of its bytes). `timestamp` (default: now, time.time()) is every
    frame's arrival time. WireError on a length out of range, with the frames before it."""
    out = []
    end = len(buf)
    pos = 0
    stamp = time.time() if timestamp is None else timestamp
    unpack = _HEAD.unpack_from
    while end - pos >= 5:
        ident, n = unpack(buf, pos)
        at = pos + 5
        fd = bool(n & FD_LEN)
        flags = 0
        if fd:
            n &= 0x7F
            if n not in FD_LENGTHS:
                raise WireError(f"CAN FD length {n} at byte {pos}: not a CAN FD length",
                                out, pos)
            if end - at < 1:
                break
            flags = buf[at]
            at += 1
        elif n > 8:
            raise WireError(f"length {n} at byte {pos}: a classic CAN frame carries at most 8",
                            out, pos)
        remote = bool(ident & RTR_FLAG)
        if remote and fd:
            raise WireError(f"a CAN FD remote frame at byte {pos}", out, pos)
        size = 0 if remote else n
        if end - at < size:
            break
        extended = bool(ident & EFF_FLAG)
        out.append(can.Message(
            timestamp=stamp, arbitration_id=ident & (EFF_MASK if extended else SFF_MASK),
            is_extended_id=extended, is_remote_frame=remote, is_error_frame=bool(ident & ERR_FLAG),
            is_fd=fd, bitrate_switch=bool(flags & BRS), error_state_indicator=bool(flags & ESI),
            dlc=n, data=None if remote else bytes(buf[at:at + size]), channel=channel,
            check=False))
        pos = at + size
    return out, pos
