"""`sea demo`'s picture, drawn by a child process that makes itself ready while the run goes.

Importing matplotlib and this package takes about a second of CPU, a fifth of the demo's whole
command. The child does it at the start, in the cores' idle time
(tools.logs.background.to_background: a lockstep run keeps both cores busy, and the child must
not take turns with the run's physics thread). It then says "ready", waits for the log's path and the picture's on stdin, draws the
plot with `plot_preset`, and answers "ok".

The caller draws the picture itself when the child is not ready yet (a short run), or fails in
any way: no matplotlib, a log without /shape, a child that died. So an error is the same as
`sea log plot`'s, and the picture never takes longer than it would without the child.
"""

from __future__ import annotations

import json
import select
import subprocess
import sys
from pathlib import Path


class WarmPlot:
    """Start it before the run; `draw` after it; `close` in any case."""

    def __init__(self):
        self.by_child = False  # whether `draw` had the child draw it
        self._said_ready = False
        self._proc = subprocess.Popen([sys.executable, "-m", "tools.cli.warm_plot"],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      stderr=subprocess.DEVNULL, text=True)

    def ready(self, timeout: float = 0.0) -> bool:
        """Whether the child has said "ready" (waiting up to `timeout` s for it)."""
        if not self._said_ready:
            out = self._proc.stdout
            self._said_ready = (bool(select.select([out], [], [], timeout)[0])
                                and out.readline().strip() == "ready")
        return self._said_ready

    def draw(self, log: str | Path, out: str | Path) -> Path:
        """The shape preset of `log` saved as `out`, by the child if it is ready."""
        from .log_plot import plot_preset
        try:
            if self.ready():
                self._proc.stdin.write(json.dumps([str(log), str(out)]) + "\n")
                self._proc.stdin.close()
                if self._proc.stdout.readline().strip() == "ok":
                    self.by_child = True
                    return Path(out)
        except (OSError, ValueError):  # the child went: draw it here
            pass
        finally:
            self.close()
        return plot_preset(log, out)

    def close(self) -> None:
        if self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()
        for stream in (self._proc.stdin, self._proc.stdout):
            try:
                stream.close()
            except OSError:
                pass


def main() -> int:
    from ..logs.background import to_background
    to_background()
    try:
        from .log_plot import _matplotlib, plot_preset
        _matplotlib()
    except Exception:  # no [plot] extra: the caller draws, and says so
        return 1
    print("ready", flush=True)
    line = sys.stdin.readline()
    if not line:
        return 0  # not needed after all
    log, out = json.loads(line)
    try:
        plot_preset(log, out)
    except Exception:  # the caller draws it again, and reports the error as its own
        return 1
    print("ok", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
