"""A simulated world as solids a viewer can draw: the scenery of a run's log (`/scene`, drawn by
Foxglove's 3-D panel and by `sea log render`).

Plain data, no viewer's types: `sim` depends on nothing above it, and the log writer turns
these into `foxglove.SceneUpdate` entities (tools/logs/scene.py). A solid is a box, a cylinder or a
sphere with its full extents along its own axes (a cylinder's axis is its z, as Foxglove's
`CylinderPrimitive` has it; a capsule is drawn as the cylinder of its whole length). Fixed
solids (pegs, rocks) carry their pose; moving ones (the robot's modules and trunk, a platform)
get theirs every frame from `GroundTruth.solid_poses()`, in `Scenery.moving`'s order. A pose is
(x, y, z, qw, qx, qy, qz), in metres, in the world frame (z up; the planar world is z = 0).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

KINDS = ("box", "cylinder", "sphere")


@dataclass(frozen=True)
class Solid:
    id: str
    kind: str  # one of KINDS
    size: tuple[float, float, float]  # full extents along its own x, y, z (m)
    module: int = -1  # the module it is part of (0: node 1), or -1 (the trunk, the world)
    robot: bool = True  # part of the robot (a module's, or the trunk), not of the world
    pose: tuple[float, ...] = ()  # a fixed solid's (x, y, z, qw, qx, qy, qz); () if it moves

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"solid {self.id!r}: kind {self.kind!r} is not one of {KINDS}")


@dataclass(frozen=True)
class Scenery:
    """The world's solids: `fixed` ones with their poses, `moving` ones posed each frame."""

    fixed: list[Solid] = field(default_factory=list)
    moving: list[Solid] = field(default_factory=list)
    planar: bool = False  # the world is a plane (drawn from above)
    modules: int = 0  # the robot's module count (moving solids name theirs)

    def as_dict(self) -> dict:
        """Plain lists and numbers (pickled to the log writer, kept as the log's metadata)."""
        return {"fixed": [asdict(s) for s in self.fixed],
                "moving": [asdict(s) for s in self.moving],
                "planar": self.planar, "modules": self.modules}


def yaw_lying_quaternions(yaw: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (w, x, y, z) turning a cylinder's axis (its z) onto the floor's
    heading `yaw` (rad): a quarter turn about y, then the yaw about z."""
    c = np.sqrt(0.5)
    h = np.asarray(yaw, dtype=float) / 2
    return c * np.stack([np.cos(h), -np.sin(h), np.cos(h), np.sin(h)], axis=-1)


def matrix_quaternions(mats: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (w, x, y, z) of (N, 3, 3) rotation matrices (vectorised
    Shepperd: each from its largest diagonal term, so none divides by a small number)."""
    m = np.asarray(mats, dtype=float).reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    diag = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    pick = diag.argmax(1)
    q = np.empty((len(m), 4))
    for k in range(4):
        rows = pick == k
        if not rows.any():
            continue
        r = m[rows]
        if k == 0:
            s = 2 * np.sqrt(1 + tr[rows])
            q[rows] = np.stack([s / 4, (r[:, 2, 1] - r[:, 1, 2]) / s,
                                (r[:, 0, 2] - r[:, 2, 0]) / s, (r[:, 1, 0] - r[:, 0, 1]) / s], 1)
            continue
        i, j, l = (k - 1), k % 3, (k + 1) % 3  # the axis with the largest term, the others
        s = 2 * np.sqrt(1 + r[:, i, i] - r[:, j, j] - r[:, l, l])
        out = np.empty((rows.sum(), 4))
        out[:, 0] = (r[:, l, j] - r[:, j, l]) / s
        out[:, 1 + i] = s / 4
        out[:, 1 + j] = (r[:, j, i] + r[:, i, j]) / s
        out[:, 1 + l] = (r[:, l, i] + r[:, i, l]) / s
        q[rows] = out
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)  # w >= 0: one of the two for each rotation
