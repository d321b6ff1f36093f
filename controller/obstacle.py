"""The obstacle-aided gait: travelling windows with directional compliance and an unjamming
mode, from joint torques alone (docs/controller.md, "The obstacle-aided gait").

    F_sigma = DirectionalForce(J^T tau_ext - F_offset)        (eq. 10's force, weighed)
    sigma_d <- eq. (10);  windows recirculate (eq. 16)
    kappa_u <- Unjam(tau_ext, t)                               (controller.unjam)
    theta_d = h(sigma_d, t) + kappa_u on the in-plane joints   (eqs. 11, 13)

Everything it reads is the external joint torques of each step's observation, and the step's
length: it is torque-only. It has no pose, no map and no ground truth.
"""

from __future__ import annotations

import numpy as np

from .compliance import ShapeDMP
from .compliance.directional import DirectionalForce
from .interface import torques
from .observation import Observation
from .shape_controller import ShapeController
from .shapes import WindowedSerpenoid
from .shapes.base import Embedded
from .unjam import Unjam


class ObstacleAided(ShapeController):
    """A `ShapeController` (so the command channel's kappa, omega and A0 steer it as any
    shape gait) whose setpoints also carry the unjamming turn kappa_u on the joints its
    windows drive."""

    def __init__(self, shape: Embedded, dynamics: ShapeDMP | None, unjam: Unjam, *,
                 name: str = "", robot: str = ""):
        if not isinstance(shape, Embedded) or not isinstance(shape.inner, WindowedSerpenoid):
            raise ValueError("the obstacle-aided gait runs travelling windows on a snake's "
                             "in-plane joints (shapes.in_plane(WindowedSerpenoid(...)))")
        self.unjam = unjam
        self._windows = shape.inner
        self._driven = shape.indices
        super().__init__(shape, dynamics, name=name, robot=robot)

    def reset(self, t0: float = 0.0) -> np.ndarray:
        self.unjam.reset()
        return super().reset(t0)

    def step(self, obs: Observation, dt: float) -> np.ndarray:
        tau = torques(obs, self.n_joints)
        kappa = self.unjam.update(tau, dt)
        law = self.dynamics.force_law if self.dynamics is not None else None
        if isinstance(law, DirectionalForce):  # where along the wave the contact is
            law.quadrature = self._windows.quadrature(self._clock()).T @ tau[self._driven]
        theta = self._step(tau, dt)
        if kappa:
            theta[self._driven] += kappa
        return theta

    def _clock(self) -> float:
        """The gait clock the shape runs on now: steering's (omega changed) or the time."""
        return self.shape.tau(self.t)

    @property
    def mode(self) -> dict[str, float]:
        """The unjamming state, for logs: q, z (1 while stuck), kappa_u, stalls so far."""
        u = self.unjam
        return {"q": u.q, "stuck": float(u.stuck), "kappa_u": u.kappa, "stalls": u.stalls}
