"""Where to press on the planar snake: the crests of its nominal shape, from the joint angles.

A hand that flattens a wave presses on a crest (a link far from the body's axis) towards the
axis. The experiments compute that from the controller's nominal joint angles, in the snake's
own frame, and give the push in the link's frame (`Push(frame="link")`), so it stays a press
towards the axis however the whole body turns on the ground.
"""

from __future__ import annotations

import numpy as np

from sim.physics.planar.chain import link_lengths, links
from sim.physics.planar.push import Push
from sim.world.robots import SNAKE18, RobotSpec


def lateral_offsets(joint_angles: np.ndarray, spec: RobotSpec = SNAKE18):
    """Each link's signed distance from the body's principal axis, and the axis's normal."""
    centres, angles = links(joint_angles, spec)
    mass = link_lengths(spec)  # links of equal density
    mean = (mass[:, None] * centres).sum(0) / mass.sum()
    d = centres - mean
    cov = (mass[:, None, None] * d[:, :, None] * d[:, None, :]).sum(0)
    _, vecs = np.linalg.eigh(cov)
    normal = vecs[:, 0]  # the smaller spread: across the body
    return d @ normal, normal, angles


def crest_push(joint_angles: np.ndarray, near_link: int, force: float, start: float, end: float,
               spec: RobotSpec = SNAKE18) -> Push:
    """A press of `force` N towards the axis on the crest link nearest `near_link`: the link
    with the largest lateral offset among it and its neighbours."""
    offset, normal, angles = lateral_offsets(joint_angles, spec)
    lo, hi = max(0, near_link - 1), min(len(offset), near_link + 2)
    link = lo + int(np.argmax(np.abs(offset[lo:hi])))
    inward = -np.sign(offset[link]) * normal * force
    c, s = np.cos(angles[link]), np.sin(angles[link])
    local = (float(c * inward[0] + s * inward[1]), float(-s * inward[0] + c * inward[1]))
    return Push(link, local, start, end, frame="link")


def link_of_arc(s: float, n_joints: int) -> int:
    """The link nearest arc length s of the shape (s_i = 2 pi i / N for joint i): joint i
    sits between links i and i + 1."""
    i = s * n_joints / (2 * np.pi)
    return int(np.clip(round(i + 0.5), 0, n_joints))

