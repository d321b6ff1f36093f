"""One run of the daemon on a 3-D (MuJoCo) world, with samples of the ground truth and a
picture: what fig6, fig7 and fig9 share."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .session import daemon_run


def run_3d(controller: str, constants: dict, world: str, duration: float, log: Path, *,
           robot: str = "snake18", ramp: float = 1.0, sample: Callable | None = None,
           picture_at: float | None = None, view: dict | None = None,
           until: Callable | None = None, wrap: Callable | None = None
           ) -> tuple[dict, list, str | None]:
    """The daemon's summary, `sample(backend)` every 0.1 s of the run, and how the picture
    `log`.png (taken at `picture_at` s) was made; `until(backend)`, checked as often, ends the
    run with its reason. The daemon itself places the hexapod standing in the controller's
    nominal stance."""
    samples: list = []
    pictures: list[str] = []

    def watch(backend):
        if sample is not None:
            samples.append(sample(backend))
        if picture_at is not None and not pictures and backend.time >= picture_at:
            from sim.physics.mujoco.render import picture
            pictures.append(picture(backend, log.with_suffix(".png"), **(view or {})))
        return until(backend) if until is not None else None

    summary = daemon_run(controller, constants, world, duration, log, robot=robot, ramp=ramp,
                         until=watch, wrap=wrap)
    return summary, samples, pictures[0] if pictures else None
