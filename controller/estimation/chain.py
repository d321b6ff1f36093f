"""A snake's modules from its joint angles: each module's frame and centre in the frame of
the chain's root (forward kinematics), which is all the virtual chassis needs of the shape.

Module i is a rigid link of length L. Its frame has x along the body towards the head, and z
up when the snake lies straight on level ground; its centre is L/2 behind its head-side face,
along -x. Joint i turns about `axes[i]` (in the frames of the modules it joins), where
`joint_side` says: "head", at module i's head-side face, turning module i against module i - 1
(or against the root, for i = 0); "tail", at its tail-side face, turning module i + 1 against
module i (the last joint turns nothing). The robots' chains (`CHAINS`) are held against their
simulated bodies by tests/test_estimation.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotations import axis_angle, chain_products, principal


@dataclass(frozen=True)
class SnakeChain:
    name: str
    module_length: float  # m
    axes: np.ndarray  # (n, 3) each joint's unit axis
    joint_side: str = "head"  # "head" or "tail" (module docstring)

    def __post_init__(self) -> None:
        if self.joint_side not in ("head", "tail"):
            raise ValueError(f"joint_side is head or tail, not {self.joint_side!r}")
        a = np.asarray(self.axes, dtype=float)
        object.__setattr__(self, "_principal", bool(np.all(np.sort(a, axis=1) == [0, 0, 1])))

    @property
    def n(self) -> int:
        return len(self.axes)

    def frames(self, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rotations (n, 3, 3), centres (n, 3)) of the modules in the root's frame, from the
        joint angles (n,)."""
        q = np.asarray(joints, dtype=float)
        if q.shape != (self.n,):
            raise ValueError(f"{self.name}: {self.n} joint angles, not shape {q.shape}")
        turn = principal(self.axes, q) if self._principal else axis_angle(self.axes, q)
        rot = chain_products(turn, self.joint_side == "head")
        step = rot[:, :, 0] * -self.module_length  # face to face: a module's length along -x
        centres = np.empty((self.n, 3))
        centres[0] = 0.0
        np.cumsum(step[:-1], axis=0, out=centres[1:])  # the modules' head-side faces
        centres += 0.5 * step
        return rot, centres


def _alternating(n: int) -> np.ndarray:
    """z (lateral, in the floor's plane) for joints 0, 2, ..., y (dorsal) for 1, 3, ..."""
    axes = np.zeros((n, 3))
    axes[0::2, 2] = 1.0
    axes[1::2, 1] = 1.0
    return axes


# The SEA snake of the paper's robot (5.08 cm diameter, 6.39 cm long modules): the 3-D body,
# whose joint i sits at module i's head-side face, and the planar world's, whose yaw joints
# sit at the tail-side faces of modules 1, 3, ... (docs/simulator.md).
CHAINS: dict[str, SnakeChain] = {
    "snake18": SnakeChain("snake18", 0.0639, _alternating(18), "head"),
    "snake18-planar": SnakeChain("snake18-planar", 0.0639, _alternating(18), "tail"),
}


def chain(name: str) -> SnakeChain:
    try:
        return CHAINS[name]
    except KeyError:
        raise ValueError(f"no kinematic chain {name!r}; there are {', '.join(CHAINS)}") from None
