"""One run of the daemon on a 3-D (MuJoCo) world, with samples of the ground truth and a
picture: what fig6, fig7 and fig9 share."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from controller.registry import build
from tools.control import Session, run_session


def run_3d(controller: str, constants: dict, world: str, duration: float, log: Path, *,
           robot: str = "snake18", ramp: float = 1.0, initial_joints: bool = False,
           sample: Callable | None = None, picture_at: float | None = None,
           view: dict | None = None) -> tuple[dict, list, str | None]:
    """The daemon's summary, `sample(backend)` every 0.1 s of the run, and how the picture
    `log`.png (taken at `picture_at` s) was made. `initial_joints` places the robot in the
    controller's nominal shape (the hexapod must start standing)."""
    ctl = build(controller, constants)
    samples: list = []
    pictures: list[str] = []

    def watch(backend):
        if sample is not None:
            samples.append(sample(backend))
        if picture_at is not None and not pictures and backend.time >= picture_at:
            from sim.mujoco.render import picture
            pictures.append(picture(backend, log.with_suffix(".png"), **(view or {})))
        return None

    options = {"initial_joints": ctl.reset(0.0)} if initial_joints else {}
    log.parent.mkdir(parents=True, exist_ok=True)
    summary = run_session(Session(ctl, robot=robot, sim=world, duration=duration, ramp=ramp,
                                  log=str(log), can_log=False, until=watch,
                                  world_options=options))
    if summary["exit"] != 0:
        raise RuntimeError(f"{controller} on {world}: the daemon stopped: {summary['reason']}")
    return summary, samples, pictures[0] if pictures else None
