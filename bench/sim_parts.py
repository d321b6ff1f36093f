"""Benchmark of the parts issue 15's seventh pass changed, each against its old path in the same
run (BENCHMARKS.md, "Issue 15, seventh pass"):

    python bench/sim_parts.py [--repeats 7] [--json]

1. The ideal joints' period (`IdealBackend.step(0.01)`, 18 joints, ten 1 ms substeps): the
   compiled call (sim/module/_motor.c `ideal_period`) against the numpy loop (the kernel switched
   off,
   as SEA_SIM_NUMPY=1 does).
2. A SYNC's 18 FEEDBACK frames from the simulated modules to the in-process bus, with a tap
   on it as the daemon's raw-frame log has: in one call (`send_all`) against one `send` each.
3. Reading a minute's log (a 60 s lockstep run of `sea control --sim pegs:1`, written first):
   one channel (/shape, what `sea log plot`'s preset reads), every channel, and the metadata,
   through tools/logs/scan.py (`read_messages`, `read_metadata`) against the mcap library's
   StreamReader (as read_messages read them before: every record parsed, JSON by `json`; no
   CRC checked, where tools/logs/scan.py checks every chunk's).

Each figure is the best of `--repeats` (a part's own cost, not the machine's drift).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader

from sim.module import motor
from sim.bus.inprocess import pair
from sim.world.robots import SNAKE18
from sim.physics.backend import ideal_backend
from sim.bus.server import SimulatedModules
from tools.cli import main as sea
from tools.logs.reader import read_messages, read_metadata


def best(fn, repeats: int, inner: int = 1) -> float:
    """The best time of `fn` (s per call) over `repeats` rounds of `inner` calls."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - t) / inner)
    return min(times)


def ideal_period(repeats: int) -> dict:
    def backend():
        b = ideal_backend(SNAKE18)
        b.command(np.ones(b.n, int), np.full(b.n, 0.3), np.zeros(b.n), np.full(b.n, 5.0),
                  np.full(b.n, 2.0))
        return b
    b = backend()
    compiled = best(lambda: b.step(0.01), repeats, 500)
    kept, motor._motor = motor._motor, None
    try:
        b = backend()
        plain = best(lambda: b.step(0.01), repeats, 500)
    finally:
        motor._motor = kept
    return {"compiled_us": compiled * 1e6, "numpy_us": plain * 1e6, "ratio": plain / compiled}


def feedback_frames(repeats: int) -> dict:
    host, modules = pair(lambda bus: SimulatedModules(bus, "snake18"))
    try:
        host.taps.append(lambda msg: None)
        fw = modules.firmware
        frames = [(0x180 + i + 1, bytes(8)) for i in range(18)]

        def one_by_one():
            for f in frames:
                fw.send(*f)
            host.take_answers()

        def at_once():
            fw.send_all(frames)
            host.take_answers()
        old = best(one_by_one, repeats, 2000)
        new = best(at_once, repeats, 2000)
    finally:
        host.shutdown()
    return {"send_all_us": new * 1e6, "one_by_one_us": old * 1e6, "ratio": old / new}


def records(path: Path):
    """Every record by the mcap library's StreamReader, in file order."""
    with open(path, "rb") as f:
        yield from StreamReader(f, skip_magic=False).records


def library_read(path: Path, topics: set[str] | None) -> int:
    """read_messages as it was: every record through the mcap library, JSON by `json`."""
    channels, n = {}, 0
    for r in records(path):
        if isinstance(r, Channel):
            channels[r.id] = r
        elif isinstance(r, Message) and r.channel_id in channels:
            c = channels[r.channel_id]
            if (topics is None or c.topic in topics) and c.message_encoding == "json":
                json.loads(r.data)
                n += 1
    return n


def log_reading(repeats: int) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "run.mcap"
        with contextlib.redirect_stdout(io.StringIO()):  # the run's summary: not this bench's
            assert sea(["control", "--sim", "pegs:1", "--duration", "60", "--quiet",
                        "--log", str(path)]) == 0
        json_topics = {"/joints", "/shape", "/loop", "/events", "/can", "/world"}
        out = {"log_bytes": path.stat().st_size}
        for name, topics in (("shape", {"/shape"}), ("json_channels", json_topics)):
            new = best(lambda: sum(1 for _ in read_messages(path, topics)), repeats)
            old = best(lambda: library_read(path, topics), repeats)
            out[name] = {"scan_s": new, "library_s": old, "ratio": old / new}
        new = best(lambda: read_metadata(path), repeats)
        old = best(lambda: {r.name: dict(r.metadata) for r in records(path)
                            if isinstance(r, Metadata)}, repeats)
        out["metadata"] = {"scan_s": new, "library_s": old, "ratio": old / new}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out = {"ideal_period": ideal_period(args.repeats),
           "feedback_frames": feedback_frames(args.repeats),
           "log_reading": log_reading(max(3, args.repeats // 2))}
    if args.json:
        print(json.dumps(out))
        return
    i, f, r = out["ideal_period"], out["feedback_frames"], out["log_reading"]
    print(f"ideal joints, one 10 ms period: compiled {i['compiled_us']:.1f} us, numpy "
          f"{i['numpy_us']:.1f} us (x{i['ratio']:.1f})")
    print(f"a SYNC's 18 FEEDBACK frames to the in-process bus: send_all {f['send_all_us']:.1f} us, "
          f"one by one {f['one_by_one_us']:.1f} us (x{f['ratio']:.2f})")
    print(f"a 64 s run's log ({r['log_bytes'] / 1e6:.1f} MB):")
    for name in ("shape", "json_channels", "metadata"):
        p = r[name]
        print(f"  {name}: tools.logs.scan {p['scan_s'] * 1e3:.1f} ms, the mcap library's "
              f"StreamReader {p['library_s'] * 1e3:.1f} ms (x{p['ratio']:.1f})")


if __name__ == "__main__":
    main()
