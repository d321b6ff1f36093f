"""The virtual chassis (Rollinson and Choset, IROS 2011; Advanced Robotics 26(17), 2012): a body
frame for a snake whose shape keeps changing, so that the robot's motion through the world can
be told apart from its shape.

Its origin is the centroid of the module centres. Its x axis is their first principal axis
(the largest singular vector of the centred positions), pointing towards the head, its sign
kept continuous: the sign that keeps the axis closest to its last value, and where there is
none (the start) or the axis has swung too far for that to say (the first two principal axes
trading places), the sign that puts the head module in front of the centroid. A heading must
not turn round in a cycle because the body curled. Its z axis is the
modules' mean dorsal axis (each module's z), made orthogonal to x; y completes the frame.

The dorsal axis is our choice where the paper's lab takes the second principal axis: that axis
is undefined for the straight body every run starts in, and for a planar wave it is the
in-plane one, so the two frames agree there up to the axis order. The same function gives the
estimate (from the joint angles, in the chain's root frame) and the simulator's truth (from the
true module poses in the world), so the two are the same frame of the same body.
"""

from __future__ import annotations

import math

import numpy as np

from .rotations import cross

KEEP = 0.5  # |x . last x| at least this: the sign is the last axis's


def virtual_chassis(rotations: np.ndarray, centres: np.ndarray,
                    previous_x: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(chassis rotation (3, 3) in the frame the modules are given in, its origin (3,)), from
    each module's rotation (n, 3, 3) and centre (n, 3), head first. `previous_x`: the chassis's
    last x axis in that frame, for the sign of a curled body."""
    centres = np.asarray(centres, dtype=float)
    if centres.shape[1] == 2:  # a planar world's centres: on z = 0
        centres = np.concatenate([centres, np.zeros((len(centres), 1))], axis=1)
    origin = centres.sum(axis=0) / len(centres)
    spread = centres - origin
    x = np.linalg.eigh(spread.T @ spread)[1][:, -1]  # the largest singular vector
    along = float(previous_x @ x) if previous_x is not None else 0.0
    if abs(along) < KEEP:
        along = float(spread[0] @ x)  # the head's side
    if along < 0:
        x = -x
    z = np.asarray(rotations, dtype=float)[:, :, 2].sum(axis=0) / len(centres)
    z = z - (z @ x) * x
    norm = math.sqrt(z @ z)
    if norm < 1e-9:  # every module's dorsal axis along the body: none across it to keep
        z = cross(x, np.array([0.0, 1.0, 0.0]) if abs(x[1]) < 0.9 else np.array([1.0, 0, 0]))
        norm = math.sqrt(z @ z)
    z = z / norm
    return np.column_stack([x, cross(z, x), z]), origin


def body_heading(axis: np.ndarray) -> float:
    """The yaw (rad, in (-pi, pi]) of a body's mean axis in the world: the mean of its
    modules' x axes (each along the body, towards the head). Where the virtual chassis's x
    axis is the principal axis, which trades places with the second when the body curls up
    (a C, or an S pushed wide by pegs) and then turns through 90 deg or more in a cycle, the
    mean axis is a sum: it moves as smoothly as the modules do and has no sign to choose.
    For an undulating body it points along the line of travel, wobbling at the wave's
    frequency unless the body holds a whole number of waves."""
    a = np.asarray(axis, dtype=float)
    return math.atan2(a[1], a[0])
