"""What the control loop needs of a controller, whatever is inside it: the members every one
has, and the optional ones, declared (None or 0 where a controller has none), so nothing is
found by probing."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from .observation import TORQUE_ONLY, Observation


class Controller(Protocol):
    """A controller owns its clock: `reset` gives the setpoints for t0, each `step` takes the
    observation made now (controller.observation) and returns the setpoints for dt later.
    Between steps it exposes its shape state for logs (docs/daemon.md, "Logs": the `/shape`
    channel)."""

    name: str
    robot: str  # "snake18" or "hexapod12"
    n_joints: int  # modules on the bus, in node order
    names: tuple[str, ...]  # shape parameters
    t: float
    # what it reads of an observation: TORQUE_ONLY for the paper's controllers
    senses: frozenset[str]
    omega: float  # the gait's temporal frequency, rad/s (0: a static shape)
    dynamics: Any  # its shape-space dynamics (controller.compliance), None when open loop
    mode: dict[str, float] | None  # a mode of its own, for the /mode channel; None: none

    @property
    def sigma_0(self) -> np.ndarray: ...  # nominal parameters now

    @property
    def sigma_d(self) -> np.ndarray: ...  # desired (compliant) parameters now

    @property
    def force(self) -> np.ndarray: ...  # F_sigma of the last step

    @property
    def projected(self) -> np.ndarray: ...  # tau'_ext = J^T tau_ext of the last step

    def reset(self, t0: float = 0.0) -> np.ndarray: ...

    def step(self, obs: Observation, dt: float) -> np.ndarray: ...


class Declared:
    """The optional members' values for a controller that has none of its own: torque-only,
    a static shape, open loop, no mode. Controllers derive from it and set what they have."""

    senses: frozenset[str] = TORQUE_ONLY
    omega: float = 0.0
    dynamics: Any = None
    mode: dict[str, float] | None = None


DECLARED = ("name", "robot", "n_joints", "names", "senses", "omega", "dynamics", "mode", "reset",
            "step")


def check_controller(controller) -> None:
    """A TypeError naming the members of the Controller protocol that `controller` lacks (the
    optional ones default to Declared's: derive from it)."""
    missing = [m for m in DECLARED if not hasattr(controller, m)]
    if missing:
        raise TypeError(f"controller {getattr(controller, 'name', type(controller).__name__)!r} "
                        f"lacks {', '.join(missing)} of the Controller protocol "
                        "(controller.interface): derive it from controller.interface.Declared "
                        "for the optional members' defaults")


def torques(obs: Observation, n: int) -> np.ndarray:
    """The observation's external joint torques, checked (`check_torque`); a TypeError says
    how to make an observation of anything else handed in."""
    if not isinstance(obs, Observation):
        raise TypeError(f"a controller steps on an Observation (controller.observation), not "
                        f"{type(obs).__name__}: Observation.of_torque(tau_ext) for torques alone")
    return check_torque(obs.tau_ext, n)


def check_torque(tau_ext: np.ndarray, n: int) -> np.ndarray:
    """tau_ext as a finite (n,) float array, or a ValueError that says what is wrong."""
    tau = np.asarray(tau_ext, dtype=float)
    if tau.shape != (n,):
        raise ValueError(f"tau_ext must have one torque per joint ({n}), got shape {tau.shape}")
    if np.count_nonzero(np.isfinite(tau)) != n:  # every cycle: a quarter of .all()'s cost
        raise ValueError(f"tau_ext has non-finite torques at joints "
                         f"{np.flatnonzero(~np.isfinite(tau)).tolist()}")
    return tau
