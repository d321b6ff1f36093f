"""The planar snake's geometry from its joint angles, in closed form (no physics engine).

The same body as `sim.physics.planar.world`: 10 rigid links (the head module alone, eight pairs of
modules, the tail module alone) joined by the 9 yaw joints; joint j turns link j + 1 by
theta_j relative to link j (counter-clockwise positive). Positions are in the head link's
frame: its centre at the origin, pointing along +x. Every function takes joint angles of
shape (..., joints), so a whole history is one call.

A `layout` gives the modules of each link, head first: the planar world's (1, 2, ..., 2, 1),
or the 3-D snake's in the floor's plane (`paired`): its yaw joints sit between modules 1 and
2, 3 and 4, ..., so its links are the pairs (0, 1), (2, 3), ..., (16, 17), 8 joints apart.
"""

from __future__ import annotations

import numpy as np

from ...world.robots import SNAKE18, RobotSpec


def planar(spec: RobotSpec = SNAKE18) -> tuple[int, ...]:
    """The planar world's links: head and tail modules alone, the pairs between."""
    return (1,) + (2,) * (spec.n_modules // 2 - 1) + (1,)


def paired(spec: RobotSpec = SNAKE18) -> tuple[int, ...]:
    """The 3-D snake's links in the plane: every pair of modules one link."""
    return (2,) * (spec.n_modules // 2)


def link_lengths(spec: RobotSpec = SNAKE18, layout: tuple[int, ...] | None = None) -> np.ndarray:
    """Each link's length: its modules' (the planar layout by default)."""
    return np.array(layout or planar(spec), dtype=float) * spec.module_length


def links(joint_angles, spec: RobotSpec = SNAKE18, layout: tuple[int, ...] | None = None
          ) -> tuple[np.ndarray, np.ndarray]:
    """Link centres (..., links, 2) and link angles (..., links), head link at the origin along
    +x."""
    theta = np.asarray(joint_angles, dtype=float)
    lengths = link_lengths(spec, layout)
    if theta.shape[-1] != len(lengths) - 1:
        raise ValueError(f"{len(lengths)} links take {len(lengths) - 1} joint angles, "
                         f"not {theta.shape[-1]}")
    angles = np.concatenate([np.zeros(theta.shape[:-1] + (1,)), np.cumsum(theta, -1)], -1)
    u = np.stack([np.cos(angles), np.sin(angles)], -1)
    half = (lengths / 2)[:, None]
    step = u[..., :-1, :] * half[:-1] + u[..., 1:, :] * half[1:]  # centre j to centre j + 1
    centres = np.concatenate([np.zeros(theta.shape[:-1] + (1, 2)), -np.cumsum(step, -2)], -2)
    return centres, angles


def modules(joint_angles, spec: RobotSpec = SNAKE18, layout: tuple[int, ...] | None = None
            ) -> np.ndarray:
    """Module centres (..., 18, 2), head first: a lone module at its link's centre, a pair's
    head-side module half a module ahead of it, the other half a module behind."""
    layout = layout or planar(spec)
    centres, angles = links(joint_angles, spec, layout)
    u = np.stack([np.cos(angles), np.sin(angles)], -1)
    L = spec.module_length
    offset = np.concatenate([[0.0] if k == 1 else [L / 2, -L / 2] for k in layout])
    link = np.repeat(np.arange(len(layout)), layout)
    return centres[..., link, :] + u[..., link, :] * offset[:, None]
