"""A helper process's priority: the cores' idle time only. The log's writer in a lockstep run
(tools.logs.writer_process) and `sea demo`'s plotter (tools.cli.warm_plot) run beside a loop
whose thread and simulator physics thread keep both cores of a small machine busy; at their
priority a helper takes turns with the physics thread, which the loop then waits for."""

from __future__ import annotations

import os


def to_background() -> str:
    """This process to the cores' idle time: SCHED_IDLE where there is one (Linux), else
    nice 19. Returns which it got."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        return "SCHED_IDLE"
    except (AttributeError, OSError):
        try:
            os.nice(19 - os.nice(0))
        except (AttributeError, OSError):
            return "unchanged"
        return "nice 19"
