"""Pictures of the planar world that `sea sim --record` and `sea log render` write."""

from __future__ import annotations

import sys

from .bar import frame_bar, wanted


def write_pictures(out: str, pegs, frames: list, prog: str) -> None:
    """A GIF of `frames` (saying so first, with a bar on a terminal: a long run's GIF takes
    minutes), or a PNG strip."""
    from sim.physics.planar import render
    if not out.endswith(".gif"):
        render.strip(out, pegs, frames)
        print(f"sea {prog}: wrote {out}", flush=True)
        return
    print(f"sea {prog}: writing {out}, {len(frames)} frames (Ctrl-C stops it; the file is then "
          "incomplete)", file=sys.stderr, flush=True)
    with frame_bar(len(frames), wanted()) as advance:
        render.animate(out, pegs, frames, progress=advance)
    print(f"sea {prog}: wrote {out} ({len(frames)} frames)", flush=True)
