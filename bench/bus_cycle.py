"""Benchmark of the bus cycle for 18 modules (issue 2, item 7).

    python bench/bus_cycle.py [--cycles 3000] [--json]

1. Codec time per frame, ours (struct / numpy, generated from the frame table) against cantools'
   encode/decode with the shipped DBC, in the same run.
2. One `ModuleGroup.cycle()` over python-can's virtual bus with 18 simulated modules answering
   (lockstep, ideal backend): wall time, host-side CPU time (the calling thread plus the driver's
   receiver thread, read from their CPU clocks) and the simulator's CPU time, p50 and p99.
   Baseline, same run: a bare python-can round trip of the same 24 frames (host sends 5 + 1,
   a responder thread answers 18 canned frames), no protocol code on either side.
3. Frames per cycle, and the highest control rate the schedule allows at 1 Mbit/s with
   worst-case bit stuffing at 100 % and 70 % load.
"""

from __future__ import annotations

import argparse
import json
import platform
import struct
import threading
import time
import timeit
import uuid

import can
import cantools
import numpy as np

from sea_modules import ModuleGroup
from sea_modules.bus import open_bus
from sea_modules.busload import frame_bits, max_rate
from sea_modules.driver import decode_feedback
from sea_modules.protocol import FEEDBACK, GROUP_POS, SYNC, dbc
from sea_modules.protocol.layout import TYPES
from sim.bus.server import SimulatedModules

N = 18


def per_call_us(stmt: str, ns: dict, repeat: int) -> float:
    """Best of 5 of `repeat` runs of `stmt` (compiled inline by timeit: no call overhead)."""
    timer = timeit.Timer(stmt, globals=ns)
    return min(timer.repeat(5, repeat)) / repeat * 1e6


def codec(repeat: int = 20000) -> dict:
    db = cantools.database.load_file(str(dbc.SHIPPED))
    msg = db.get_message_by_name("FEEDBACK_5")
    values = dict(position=0.1234, deflection=0.01, torque=0.2, status=5, cycle=7)
    payload = FEEDBACK.encode(**values)
    batch = payload * N
    struct_ = struct.Struct("<" + "".join(TYPES[f.type][0] for f in FEEDBACK.fields))
    ns = dict(bare_pack=struct_.pack, bare_unpack=struct_.unpack, pack=FEEDBACK.pack,
              unpack=FEEDBACK.unpack, encode=FEEDBACK.encode,
              decode=FEEDBACK.decode, batch_decode=decode_feedback, values=values,
              payload=payload, batch=batch, N=N, msg=msg)
    out = {
        "ours_encode_us": per_call_us("pack(0.1234, 0.01, 0.2, 5, 7)", ns, repeat),
        "ours_decode_us": per_call_us("unpack(payload)", ns, repeat),
        "bare_struct_pack_us": per_call_us("bare_pack(1234, 500, 200, 5, 7)", ns, repeat),
        "bare_struct_unpack_us": per_call_us("bare_unpack(payload)", ns, repeat),
        "ours_checked_encode_us": per_call_us("encode(**values)", ns, repeat),
        "ours_checked_decode_us": per_call_us("decode(payload)", ns, repeat),
        "ours_batch_decode_per_frame_us": per_call_us("batch_decode(batch, N)", ns, repeat) / N,
        "cantools_encode_us": per_call_us("msg.encode(values)", ns, repeat // 4),
        "cantools_decode_us": per_call_us("msg.decode(payload)", ns, repeat // 4),
    }
    out["encode_speedup"] = out["cantools_encode_us"] / out["ours_encode_us"]
    out["decode_speedup"] = out["cantools_decode_us"] / out["ours_decode_us"]
    out["floor_encode_speedup"] = out["cantools_encode_us"] / out["bare_struct_pack_us"]
    out["floor_decode_speedup"] = out["cantools_decode_us"] / out["bare_struct_unpack_us"]
    out["batch_decode_speedup"] = out["cantools_decode_us"] / out["ours_batch_decode_per_frame_us"]
    return out


def pct(xs, q) -> float:
    return float(np.percentile(np.asarray(xs) * 1e6, q))


def raw_round_trip(cycles: int) -> dict:
    """Baseline: the same 24 frames with no protocol code, responder in a thread."""
    chan = f"bench-raw-{uuid.uuid4().hex[:6]}"
    host = can.Bus(interface="virtual", channel=chan)
    dev = can.Bus(interface="virtual", channel=chan)
    answers = [can.Message(arbitration_id=0x181 + i, data=bytes(8), is_extended_id=False)
               for i in range(N)]
    stop = threading.Event()

    def responder():
        while not stop.is_set():
            m = dev.recv(0.05)
            if m is not None and m.arbitration_id == 0x080:
                for a in answers:
                    dev.send(a)

    t = threading.Thread(target=responder, daemon=True)
    t.start()
    cmds = [can.Message(arbitration_id=0x100 + g, data=bytes(8), is_extended_id=False)
            for g in range(5)]
    sync = can.Message(arbitration_id=0x080, data=b"\x01", is_extended_id=False)
    lat = []
    for _ in range(cycles):
        t0 = time.perf_counter()
        for m in cmds:
            host.send(m)
        host.send(sync)
        got = 0
        while got < N:
            if host.recv(0.5) is not None:
                got += 1
        lat.append(time.perf_counter() - t0)
    stop.set()
    t.join()
    host.shutdown()
    dev.shutdown()
    return {"wall_us_p50": pct(lat, 50), "wall_us_p99": pct(lat, 99)}


def driver_cycle(cycles: int) -> dict:
    chan = f"virtual:bench-{uuid.uuid4().hex[:6]}"
    modules_bus = open_bus(chan)
    sim = SimulatedModules(modules_bus, "snake18", rate=100.0).start()
    group = ModuleGroup(chan, range(1, N + 1), feedback_timeout=0.5)
    group.discover(strict=True)
    group.enable()
    rx = time.pthread_getcpuclockid(group.receiver_thread.ident)
    sim_clock = time.pthread_getcpuclockid(sim.thread.ident)
    wall, host, simcpu = [], [], []
    sent0, recv0 = group.counters().frames_sent, group.counters().frames_received
    phase = np.linspace(0, 3 * np.pi, N)
    for c in range(cycles):
        sp = 0.5 * np.sin(2 * np.pi * 0.5 * c / 100 - phase)
        h0, r0, s0 = time.thread_time(), time.clock_gettime(rx), time.clock_gettime(sim_clock)
        t0 = time.perf_counter()
        fb = group.cycle(sp)
        t1 = time.perf_counter()
        host.append(time.thread_time() - h0 + time.clock_gettime(rx) - r0)
        simcpu.append(time.clock_gettime(sim_clock) - s0)
        wall.append(t1 - t0)
        assert fb.all_fresh
    counters = group.counters()
    group.close()
    sim.stop()
    modules_bus.shutdown()
    return {
        "wall_us_p50": pct(wall, 50), "wall_us_p99": pct(wall, 99),
        "host_cpu_us_p50": pct(host, 50), "host_cpu_us_p99": pct(host, 99),
        "sim_cpu_us_p50": pct(simcpu, 50), "sim_cpu_us_p99": pct(simcpu, 99),
        "host_frames_sent_per_cycle": (counters.frames_sent - sent0) / cycles,
        "frames_received_per_cycle": (counters.frames_received - recv0) / cycles,
        "missing_feedback": int(counters.missing_feedback.sum()),
    }


def schedule() -> dict:
    dlcs = [GROUP_POS.length] * 5 + [SYNC.length] + [FEEDBACK.length] * N
    pos_cmd = [8] * N + [SYNC.length] + [8] * N
    return {
        "frames_per_cycle": len(dlcs),
        "bits_per_cycle_worst_case": sum(frame_bits(d) for d in dlcs),
        "max_rate_hz_100pct": max_rate(dlcs, load=1.0),
        "max_rate_hz_70pct": max_rate(dlcs, load=0.7),
        "pos_cmd_schedule_max_rate_hz_100pct": max_rate(pos_cmd, load=1.0),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cycles", type=int, default=3000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    result = {
        "machine": f"{platform.python_implementation()} {platform.python_version()}, "
                   f"{platform.machine()}",
        "codec": codec(),
        "baseline_raw_round_trip": raw_round_trip(args.cycles),
        "cycle": driver_cycle(args.cycles),
        "schedule": schedule(),
    }
    cyc, base = result["cycle"], result["baseline_raw_round_trip"]
    cyc["wall_p50_vs_raw_round_trip"] = cyc["wall_us_p50"] / base["wall_us_p50"]
    if args.json:
        print(json.dumps(result, indent=2))
        return
    c, s = result["codec"], result["schedule"]
    print(f"table-driven checked codec: encode {c['ours_checked_encode_us']:.2f} us, decode "
          f"{c['ours_checked_decode_us']:.2f} us")
    print(f"codec per FEEDBACK frame: ours (generated) encode {c['ours_encode_us']:.2f} us, decode "
          f"{c['ours_decode_us']:.2f} us, batch decode {c['ours_batch_decode_per_frame_us']:.3f} us"
          f"; cantools encode {c['cantools_encode_us']:.2f} us, decode "
          f"{c['cantools_decode_us']:.2f} us")
    print(f"  speed-up: encode x{c['encode_speedup']:.1f}, decode x{c['decode_speedup']:.1f}, "
          f"batch decode x{c['batch_decode_speedup']:.0f}")
    print(f"  floor (bare struct.pack / unpack, no scaling or saturation): "
          f"{c['bare_struct_pack_us']:.3f} / {c['bare_struct_unpack_us']:.3f} us, "
          f"x{c['floor_encode_speedup']:.0f} / x{c['floor_decode_speedup']:.0f}")
    print(f"raw python-can round trip of 24 frames (baseline): p50 {base['wall_us_p50']:.0f} us,"
          f" p99 {base['wall_us_p99']:.0f} us")
    print(f"cycle() with 18 simulated modules: wall p50 {cyc['wall_us_p50']:.0f} us, p99 "
          f"{cyc['wall_us_p99']:.0f} us (x{cyc['wall_p50_vs_raw_round_trip']:.2f} baseline); "
          f"host CPU p50 {cyc['host_cpu_us_p50']:.0f} us, p99 {cyc['host_cpu_us_p99']:.0f} us; "
          f"simulator CPU p50 {cyc['sim_cpu_us_p50']:.0f} us")
    print(f"  frames per cycle: host sends {cyc['host_frames_sent_per_cycle']:.0f}, receives "
          f"{cyc['frames_received_per_cycle']:.1f}; missing feedback {cyc['missing_feedback']}")
    print(f"schedule: {s['frames_per_cycle']} frames, {s['bits_per_cycle_worst_case']} bits worst "
          f"case -> {s['max_rate_hz_100pct']:.0f} Hz at 100 % load, {s['max_rate_hz_70pct']:.0f} "
          f"Hz at 70 % (POS_CMD schedule: {s['pos_cmd_schedule_max_rate_hz_100pct']:.0f} Hz)")
    print(f"({result['machine']})")


if __name__ == "__main__":
    main()
