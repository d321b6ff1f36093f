"""What the control loop needs of a controller, whatever is inside it."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Controller(Protocol):
    """A controller owns its clock: `reset` gives the setpoints for t0, each `step` takes the
    external joint torques measured now and returns the setpoints for dt later. Between steps
    it exposes its shape state for logs (docs/daemon.md, "Logs": the `/shape` channel)."""

    name: str
    robot: str  # "snake18" or "hexapod12"
    n_joints: int  # modules on the bus, in node order
    names: tuple[str, ...]  # shape parameters
    t: float

    @property
    def sigma_0(self) -> np.ndarray: ...  # nominal parameters now

    @property
    def sigma_d(self) -> np.ndarray: ...  # desired (compliant) parameters now

    @property
    def force(self) -> np.ndarray: ...  # F_sigma of the last step

    @property
    def projected(self) -> np.ndarray: ...  # tau'_ext = J^T tau_ext of the last step

    def reset(self, t0: float = 0.0) -> np.ndarray: ...

    def step(self, tau_ext: np.ndarray, dt: float) -> np.ndarray: ...


def check_torque(tau_ext: np.ndarray, n: int) -> np.ndarray:
    """tau_ext as a finite (n,) float array, or a ValueError that says what is wrong."""
    tau = np.asarray(tau_ext, dtype=float)
    if tau.shape != (n,):
        raise ValueError(f"tau_ext must have one torque per joint ({n}), got shape {tau.shape}")
    if np.count_nonzero(np.isfinite(tau)) != n:  # every cycle: a quarter of .all()'s cost
        raise ValueError(f"tau_ext has non-finite torques at joints "
                         f"{np.flatnonzero(~np.isfinite(tau)).tolist()}")
    return tau
