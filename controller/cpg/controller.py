"""The CPG baselines of section VI as controllers: "CPG" and "CPG with force"."""

from __future__ import annotations

import numpy as np

from ..compliance import ShapeForce
from ..interface import Declared, torques
from ..observation import Observation
from .lamprey import LampreyCPG


class CPGController(Declared):
    """A `LampreyCPG` on some of the robot's joints (the in-plane ones of the snake).

    Without a force law it is the paper's "CPG". With one it is "CPG with force": the
    amplitude dynamics get F = J^T tau_ext - F_offset with J = diag(sin phase_i), the same
    amplitude force as the nine-window shape controller, whose windows travel where these
    sit on the joints. The shape parameters for logs are the amplitudes r_1..r_n.
    """

    def __init__(self, cpg: LampreyCPG, n_joints: int, indices, force_law: ShapeForce | None = None,
                 *, name: str = "", robot: str = ""):
        self.cpg, self.force_law = cpg, force_law
        self.n_joints = int(n_joints)
        self.indices = np.asarray(indices, dtype=int)
        if self.indices.shape != (cpg.n,):
            raise ValueError(f"need {cpg.n} joint indices, got {self.indices.size}")
        if force_law is not None and force_law.n != cpg.n:
            raise ValueError(f"the force law has {force_law.n} parameters, the CPG {cpg.n}")
        self.name, self.robot = name, robot
        self.names = tuple(f"r{i + 1}" for i in range(cpg.n))
        self.reset()

    def reset(self, t0: float = 0.0) -> np.ndarray:
        self.cpg.reset()
        self.t = float(t0)
        self._force = np.zeros(self.cpg.n)
        self._projected = np.zeros(self.cpg.n)
        return self._theta(self.cpg.output())

    def _theta(self, q: np.ndarray) -> np.ndarray:
        theta = np.zeros(self.n_joints)
        theta[self.indices] = q
        return theta

    def step(self, obs: Observation, dt: float) -> np.ndarray:
        tau = torques(obs, self.n_joints)
        self._projected = self.cpg.amplitude_jacobian() * tau[self.indices]  # J^T tau, J diagonal
        if self.force_law is not None:
            self._force = self.force_law.from_projection(self._projected)
        self.t += dt
        return self._theta(self.cpg.step(dt, self._force))

    @property
    def sigma_0(self) -> np.ndarray:
        return self.cpg.target.copy()

    @property
    def sigma_d(self) -> np.ndarray:
        return self.cpg.r.copy()

    @property
    def force(self) -> np.ndarray:
        return self._force.copy()

    @property
    def projected(self) -> np.ndarray:
        return self._projected.copy()
