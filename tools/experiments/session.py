"""One experiment run: the daemon (`tools.daemon.session.run_session`) on the embedded simulator,
in lockstep over its in-process CAN bus, writing an MCAP log that the experiment then reads."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from controller.observation import TORQUE_ONLY
from controller.registry import build
from tools.daemon.embedded import Embedded
from tools.daemon.session import Hooks, Session, run_session
from tools.logs.reader import read_messages


def held_at(heading: float | None):
    """The `wrap` that runs a controller with a held heading of `heading` rad (None: none,
    the controller alone)."""
    if heading is None:
        return None
    from controller.steering import held
    return lambda ctl: held(ctl, heading)


def daemon_run(controller: str, constants: dict, world: str, duration: float, log: Path, *,
               robot: str = "snake18", ramp: float = 1.0, pushes=(), until=None,
               can_log: bool = False, metadata: dict | None = None,
               world_options: dict | None = None, wrap=None,
               imu_divider: int | None = None) -> dict:
    """The daemon's summary of one lockstep run at 100 Hz. Raw CAN frames are left out of the
    log unless asked for (they are a third of its size and add nothing to the figures). The
    IMU frames (and the estimate made from them) are on for a controller that reads them, and
    off for a torque-only one unless `imu_divider` says otherwise: they change nothing of its
    run (tests/test_imu.py, docs/estimation.md) and cost a study up to twice its time."""
    ctl = build(controller, constants)
    if wrap is not None:  # e.g. the adaptive nominal (controller.steering.SteeredController)
        ctl = wrap(ctl)
    log.parent.mkdir(parents=True, exist_ok=True)
    sim = Embedded(world, pushes=list(pushes), options=world_options or {})
    if imu_divider is None:
        imu_divider = 0 if ctl.senses <= TORQUE_ONLY else 1
    session = Session(ctl, robot=robot, sim=sim, duration=duration, ramp=ramp, log=str(log),
                      can_log=can_log, imu_divider=imu_divider)
    summary = run_session(session, hooks=Hooks(until, metadata or {}))
    if summary["exit"] != 0:
        raise RuntimeError(f"{controller} on {world}: the daemon stopped: {summary['reason']}")
    return summary


def shape_series(log: Path) -> dict[str, np.ndarray]:
    """The /shape channel of a log as arrays over time: t, sigma_0, sigma_d, force (F_sigma),
    projected (J^T tau_ext)."""
    rows = [(t, m) for _, t, m in read_messages(log, {"/shape"})]
    if not rows:
        raise ValueError(f"{log}: no /shape messages")
    out = {"t": np.array([t for t, _ in rows]), "names": rows[0][1]["names"]}
    for key in ("sigma_0", "sigma_d", "force", "projected"):
        out[key] = np.array([m[key] for _, m in rows])
    return out
