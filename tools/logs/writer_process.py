"""The log writer process: `python -m tools.logs.writer_process`, started by
`tools.logs.run_log.McapLog`.

It does the log's encoding and writing on a core of its own, so the control loop only hands
over plain Python objects (pickled in batches). The way a ROS recorder runs beside the nodes it
records. The loop no longer pays for the JSON and MCAP encoding (about 200 us a cycle at
100 Hz in the same thread, BENCHMARKS.md), and no writer thread competes with it for the GIL.

The pipe, on stdin: frames of a 4-byte little-endian length and a pickle. The first holds
(path or None, metadata, live (host, port) or None, LogFile options); each later one, a list
of items for `LogFile.write`. An empty frame or the end of stdin finishes the file. So does the parent's
death: its end of the pipe closes, and a killed daemon leaves a finished log (less the batch
it had not yet handed over).

`--background` (a lockstep run's log, tools.daemon.session): the writer takes only the cores'
idle time (Linux `SCHED_IDLE`, else the lowest nice). In lockstep the daemon's thread and the
simulator's physics thread keep both cores of a small machine busy, and a writer at their
priority takes turns with the physics (which the loop then waits for), however little it has
to do. In the background it writes while they wait; if the loop outruns it, the pipe fills
and the loop waits for it (nothing is dropped, as ever). A realtime run's writer keeps its
priority: a loop that waited for a starved writer would miss its deadlines.

Answers, on stdout: one pickle, `{"ready": True, "port": PORT or None}` once the file is open
and the live view (if any) listens, then at the end `{"written": N}` or `{"error": "..."}`. SIGINT and SIGTERM are ignored: a Ctrl-C or a systemd
stop reaches the whole process group, and the daemon then closes its log itself. The writer
finishes when the daemon does.
"""

from __future__ import annotations

import pickle
import signal
import struct
import sys

from .background import to_background
from .writer import LogFile

LENGTH = struct.Struct("<I")


def read_frame(stream) -> bytes | None:
    """One frame's payload; None at the end of the stream (or a torn last frame)."""
    head = stream.read(LENGTH.size)
    if len(head) < LENGTH.size:
        return None
    (n,) = LENGTH.unpack(head)
    data = stream.read(n)
    return data if len(data) == n else None


def answer(out, message: dict) -> None:
    try:
        out.write(pickle.dumps(message))
        out.flush()
    except BrokenPipeError:  # the parent went: nobody to tell (the file is finished)
        pass


def serve(inp, out) -> int:
    first = read_frame(inp)
    if first is None:
        return 0  # the parent went before it said anything
    try:
        path, metadata, live, options = pickle.loads(first)
        log = LogFile(path, metadata, live, **options)
    except OSError as exc:  # the disk, or the live view's port: the environment's
        answer(out, {"error": exc.strerror or str(exc), "errno": exc.errno,
                     "filename": exc.filename})
        return 1
    except Exception as exc:
        answer(out, {"error": f"{type(exc).__name__}: {exc}"})
        return 1
    answer(out, {"ready": True, "port": log.port})
    try:
        while True:
            frame = read_frame(inp)
            if not frame:
                break
            for item in pickle.loads(frame):
                log.write(item)
        log.finish()
    except Exception as exc:  # the disk, most likely: the parent reports it
        answer(out, {"error": f"{type(exc).__name__}: {exc}"})
        return 1
    answer(out, {"written": log.written})
    return 0


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if "--background" in (sys.argv[1:] if argv is None else argv):
        to_background()
    return serve(sys.stdin.buffer, sys.stdout.buffer)


if __name__ == "__main__":
    sys.exit(main())
