"""`sea log busload`: a run's bus load per second, and its schedule: the frames every control
cycle carries by kind, what they load a 1 Mbit/s classic CAN bus with at the run's rate, and
what a faster schedule would need (docs/protocol.md, "Bus load")."""

from __future__ import annotations

import math
from collections import Counter, defaultdict

from sea_modules.busload import fd_frame_time, frame_bits
from sea_modules.protocol import classify

PER_CYCLE = ("SYNC", "GROUP_POS", "POS_CMD", "FEEDBACK", "TELEMETRY", "IMU_GYRO", "IMU_ACCEL")
IMU = ("IMU_GYRO", "IMU_ACCEL")
PACKED_BYTES = 8  # one frame of six 10-bit readings (60 bits) and a cycle echo would not fit
#   with 16-bit readings: 10 bits each, +-16 rad/s at 0.03 rad/s, is what one frame allows


def per_second(frames, bitrate: float) -> list[dict]:
    """Each whole second of the run's clock (the still phase before t = 0 included): frames,
    bits with worst-case stuffing, and the share of the bus."""
    bits: dict[int, int] = defaultdict(int)
    count: dict[int, int] = defaultdict(int)
    for t, _, data in frames:
        second = math.floor(t)
        bits[second] += frame_bits(len(data))
        count[second] += 1
    return [{"second": s, "frames": count[s], "bits": bits[s],
             "load_pct": round(100.0 * bits[s] / bitrate, 2)} for s in sorted(bits)]


def schedule(frames, bitrate: float, rate: float | None = None) -> dict:
    """The run's schedule from its control cycles (t >= 0): frames a cycle by kind, the rest
    per second; the load at the run's rate (or `rate`) and at twice it, and what twice it
    would need of the IMU frames: fewer of them, one packed frame, or CAN FD."""
    kinds: Counter = Counter()
    times = []
    bits_of: dict[str, int] = {}
    for t, fid, data in frames:
        if t < 0:
            continue
        hit = classify(fid)
        name = hit[0].name if hit else "unknown"
        kinds[name] += 1
        bits_of[name] = frame_bits(len(data))
        if name == "SYNC":
            times.append(t)
    if len(times) < 2:
        raise ValueError("fewer than two control cycles in the log: no schedule to show")
    span = times[-1] - times[0]
    cycles = len(times)
    gaps = sorted(b - a for a, b in zip(times, times[1:]) if b > a)
    run_rate = rate or 1.0 / gaps[len(gaps) // 2]  # the median period
    cycle = {k: kinds[k] / cycles for k in PER_CYCLE if kinds[k]}
    other = {k: n / (span + 1.0 / run_rate) for k, n in kinds.items() if k not in PER_CYCLE}
    per_cycle_bits = sum(n * bits_of[k] for k, n in cycle.items())
    imu_bits = sum(cycle.get(k, 0) * bits_of.get(k, 0) for k in IMU)
    background = sum(r * bits_of[k] for k, r in other.items())

    def load(hz: float, cycle_bits: float, extra_seconds: float = 0.0) -> float:
        return round(100.0 * ((cycle_bits * hz + background) / bitrate + extra_seconds * hz), 1)

    double = 2 * run_rate
    imu_frames = sum(cycle.get(k, 0) for k in IMU)
    options = {
        "as_is": load(double, per_cycle_bits),
        "imu_every_other_sync": load(double, per_cycle_bits - imu_bits / 2),
        "imu_every_fourth_sync": load(double, per_cycle_bits - 3 * imu_bits / 4),
        "one_packed_imu_frame": load(double, per_cycle_bits - imu_bits
                                     + imu_frames / 2 * frame_bits(PACKED_BYTES)),
        "imu_on_can_fd_1_5_mbit": load(double, per_cycle_bits - imu_bits,
                                       imu_frames / 2 * fd_frame_time(12)),
    }
    return {"rate_hz": round(run_rate, 3), "cycles": cycles, "per_cycle": cycle,
            "per_second": {k: round(r, 2) for k, r in other.items()},
            "bits_per_cycle": round(per_cycle_bits, 1), "load_pct": load(run_rate, per_cycle_bits),
            "imu_rate_hz": round(run_rate * imu_frames / 2 / max(cycle.get("FEEDBACK", 1), 1), 2),
            "at_double_rate_hz": round(double, 3), "at_double_rate_pct": options}


def text(rows: list[dict], plan: dict | None, bitrate: float) -> str:
    """The table and the schedule, as `sea log busload` prints them."""
    out = [f"{'second':>6s} {'frames':>7s} {'bits':>8s} {'load %':>7s}   (worst-case stuffing, "
           f"{bitrate / 1e6:g} Mbit/s)"]
    out += [f"{r['second']:6d} {r['frames']:7d} {r['bits']:8d} {r['load_pct']:7.2f}" for r in rows]
    if plan is None:
        return "\n".join(out)
    cycle = ", ".join(f"{k} {v:g}" for k, v in plan["per_cycle"].items())
    rest = ", ".join(f"{k} {v:g}/s" for k, v in plan["per_second"].items()) or "none"
    out += ["", f"schedule at {plan['rate_hz']:g} Hz ({plan['cycles']} cycles): a cycle carries "
            f"{cycle} ({plan['bits_per_cycle']:g} bits); besides, {rest}",
            f"  the bus at {plan['rate_hz']:g} Hz: {plan['load_pct']:g} % (IMU samples at "
            f"{plan['imu_rate_hz']:g} Hz a module)"]
    d = plan["at_double_rate_pct"]
    hz = plan["at_double_rate_hz"]
    out.append(f"  at {hz:g} Hz (the bus takes at most 100 %):")
    for key, what in (("as_is", "as it is"),
                      ("imu_every_other_sync", f"the IMU every other SYNC ({hz / 2:g} Hz, "
                                               "imu_divider 2)"),
                      ("imu_every_fourth_sync", f"the IMU every fourth SYNC ({hz / 4:g} Hz, "
                                                "imu_divider 4)"),
                      ("one_packed_imu_frame", "each IMU sample in one classic frame (six "
                                               "10-bit readings, +-16 rad/s at 0.03 rad/s)"),
                      ("imu_on_can_fd_1_5_mbit", "each IMU sample in one 12-byte CAN FD frame "
                                                 "at 1/5 Mbit/s, the rest classic")):
        out.append(f"    {d[key]:6.1f} %  {'fits' if d[key] <= 100 else 'does not fit'}: {what}")
    return "\n".join(out)
