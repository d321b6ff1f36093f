"""CAN frame lengths in bits and what they allow (classic CAN 2.0, worst-case bit stuffing).

A classic data frame with an 11-bit id and n data bytes has 47 + 8n bits including the
3-bit interframe space; the 34 + 8n bits from start-of-frame to the CRC are subject to stuffing,
at worst one stuff bit per 4 bits after the first: floor((34 + 8n - 1) / 4). So 8 bytes take
111 bits, 135 worst case; 1 byte 55, 65 worst case (64 + 47 + floor(97 / 4) for 8 bytes: the
stuff bits that can fall in the 97 bits that are stuffed).
"""

from __future__ import annotations


def frame_bits(dlc: int, *, extended: bool = False, worst_case: bool = True) -> int:
    """Bits on the wire for one classic data frame of `dlc` bytes."""
    if not 0 <= dlc <= 8:
        raise ValueError(f"classic CAN carries 0..8 bytes, not {dlc}")
    overhead, stuffable = (67, 54) if extended else (47, 34)
    bits = overhead + 8 * dlc
    if worst_case:
        bits += (stuffable + 8 * dlc - 1) // 4
    return bits


def max_rate(frame_dlcs: list[int], bitrate: float = 1_000_000, load: float = 1.0) -> float:
    """Highest cycle rate (Hz) at which a cycle of these frames fits in `load` of the bus."""
    bits = sum(frame_bits(d) for d in frame_dlcs)
    return bitrate * load / bits


def fd_frame_time(dlc_bytes: int, *, nominal: float = 1_000_000, data: float = 5_000_000,
                  worst_case: bool = True) -> float:
    """Seconds on the wire for one CAN FD data frame of `dlc_bytes` (0..64) with an 11-bit id
    and the bit-rate switch: its arbitration and end (SOF to BRS, 17 bits; CRC delimiter to
    interframe space, 13) at the nominal rate, the rest at the data rate (ESI, DLC, the data,
    the stuff count, a 17-bit CRC up to 16 bytes or 21 above, and its fixed stuff bits), with
    worst-case dynamic stuffing, one bit in four, before the CRC (or none). A 12-byte frame takes
    94 to 110 us at 1/2 Mbit/s, 55 to 64 us at 1/5 Mbit/s."""
    if dlc_bytes not in (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64):
        raise ValueError(f"CAN FD carries 0..8, 12, 16, 20, 24, 32, 48 or 64 bytes, not "
                         f"{dlc_bytes}")
    crc = 17 if dlc_bytes <= 16 else 21
    slow = 17 + 13 + ((17 - 1) // 4 if worst_case else 0)
    fast = 1 + 4 + 8 * dlc_bytes + 4 + crc + (crc + 3) // 4
    if worst_case:
        fast += (5 + 8 * dlc_bytes) // 4
    return slow / nominal + fast / data
