"""Where to press on the planar snake: the crests of its nominal shape, from the joint angles.

A hand that flattens a wave presses on a crest (a link far from the body's axis) towards the
axis. The experiments compute that from the controller's nominal joint angles, in the snake's
own frame, and give the push in the link's frame (`Push(frame="link")`), so it stays a press
towards the axis however the whole body turns on the ground.
"""

from __future__ import annotations

import numpy as np

from sim.planar.world import Push
from sim.robots import SNAKE18, RobotSpec


def link_lengths(spec: RobotSpec = SNAKE18) -> np.ndarray:
    """The planar links: head and tail modules alone, the pairs between (sim.planar.world)."""
    n_joints = spec.n_modules // 2
    return np.array([1] + [2] * (n_joints - 1) + [1]) * spec.module_length


def chain(joint_angles: np.ndarray, spec: RobotSpec = SNAKE18) -> tuple[np.ndarray, np.ndarray]:
    """Link centres (n_links, 2) and link angles, head link at the origin along +x; joint j
    turns link j + 1 by joint_angles[j] relative to link j (the simulator's convention)."""
    lengths = link_lengths(spec)
    angles = np.concatenate([[0.0], np.cumsum(joint_angles)])
    u = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    centres = np.zeros((len(lengths), 2))
    for j in range(1, len(lengths)):  # tailward: back half of link j-1, then half of link j
        centres[j] = centres[j - 1] - u[j - 1] * lengths[j - 1] / 2 - u[j] * lengths[j] / 2
    return centres, angles


def lateral_offsets(joint_angles: np.ndarray, spec: RobotSpec = SNAKE18):
    """Each link's signed distance from the body's principal axis, and the axis's normal."""
    centres, angles = chain(joint_angles, spec)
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

