"""Rotation matrices, vectorised over modules: axis-angle to matrix and back (SO(3)'s exp and
log), the roll, pitch and yaw of a frame (Z-Y-X Euler angles, aerospace order), and an
angle's wrap."""

from __future__ import annotations

import math

import numpy as np


def wrap(angle):
    """An angle (rad; a number or an array) in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def hat(v: np.ndarray) -> np.ndarray:
    """(..., 3) vectors -> (..., 3, 3) skew matrices, hat(a) b = a x b."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def exp(v: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors -> (..., 3, 3) rotations (Rodrigues' formula,
    cos t I + sin t / t [v]x + (1 - cos t) / t^2 v v^T, with its series near t = 0)."""
    v = np.asarray(v, dtype=float)
    t2 = (v * v).sum(axis=-1)
    t = np.sqrt(t2)
    small = t < 1e-4
    safe = np.where(small, 1.0, t)
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    out = b[..., None, None] * (v[..., :, None] * v[..., None, :])
    av = a[..., None] * v
    c = np.cos(t)
    out[..., 0, 0] += c
    out[..., 1, 1] += c
    out[..., 2, 2] += c
    out[..., 0, 1] -= av[..., 2]
    out[..., 1, 0] += av[..., 2]
    out[..., 0, 2] += av[..., 1]
    out[..., 2, 0] -= av[..., 1]
    out[..., 1, 2] -= av[..., 0]
    out[..., 2, 1] += av[..., 0]
    return out


def exp1(v: np.ndarray) -> np.ndarray:
    """`exp` of one rotation vector, in scalar arithmetic (a tenth of the array form's cost)."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    t2 = x * x + y * y + z * z
    if t2 < 1e-8:
        a, b, c = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 - t2 / 2.0
    else:
        t = math.sqrt(t2)
        a, b, c = math.sin(t) / t, (1.0 - math.cos(t)) / t2, math.cos(t)
    return np.array([[c + b * x * x, b * x * y - a * z, b * x * z + a * y],
                     [b * x * y + a * z, c + b * y * y, b * y * z - a * x],
                     [b * x * z - a * y, b * y * z + a * x, c + b * z * z]])


def principal(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotations by `angles` (n,) about `axes` (n, 3), each a unit x, y or z axis, built from
    their cosines and sines directly."""
    about = np.argmax(axes, axis=1)
    n = np.arange(len(angles))
    i, j = (about + 1) % 3, (about + 2) % 3  # the turning plane of each
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((len(angles), 3, 3))
    out[n, about, about] = 1.0
    out[n, i, i] = out[n, j, j] = c
    out[n, i, j], out[n, j, i] = -s, s
    return out


def chain_products(turns: np.ndarray, head: bool) -> np.ndarray:
    """The running products of rotations (n, 3, 3): R_i = T_0 T_1 ... T_i (`head`), or
    R_0 = I, R_i = T_0 ... T_(i-1); by doubling (log2 n batched products, not n)."""
    out = turns.copy() if head else np.concatenate([np.eye(3)[None], turns[:-1]])
    d = 1
    while d < len(out):
        out[d:] = out[:-d] @ out[d:]
        d *= 2
    return out


def log(r: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 3) rotation vectors (angles below pi)."""
    r = np.asarray(r, dtype=float)
    cos = np.clip((np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(cos)
    w = np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0],
                  r[..., 1, 0] - r[..., 0, 1]], axis=-1)
    small = theta < 1e-6
    scale = np.where(small, 0.5 + theta ** 2 / 12.0, theta / (2.0 * np.sin(np.where(small, 1.0,
                                                                                      theta))))
    return w * scale[..., None]


def axis_angle(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotations by `angles` (...,) about unit `axes` (..., 3)."""
    return exp(np.asarray(axes, dtype=float) * np.asarray(angles, dtype=float)[..., None])


def euler_zyx(r: np.ndarray) -> np.ndarray:
    """(..., 3, 3) frames in the world -> (..., 3) roll, pitch, yaw, rad: r = Rz(yaw) Ry(pitch)
    Rx(roll). Yaw is the heading of the frame's x axis in the floor's plane."""
    r = np.asarray(r, dtype=float)
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    return np.stack([roll, pitch, yaw], axis=-1)


def euler1(r: np.ndarray) -> tuple[float, float, float]:
    """`euler_zyx` of one frame, in scalar arithmetic."""
    (r00, _, _), (r10, _, _), (r20, r21, r22) = r.tolist()
    return (math.atan2(r21, r22), -math.asin(min(1.0, max(-1.0, r20))), math.atan2(r10, r00))


def nearest(m: np.ndarray) -> np.ndarray:
    """The rotation nearest to a 3 x 3 matrix (its polar factor, with det +1)."""
    u, _, vt = np.linalg.svd(m)
    out = u @ vt
    if np.linalg.det(out) < 0:
        u[:, -1] *= -1
        out = u @ vt
    return out


def from_euler_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """The frame with these roll, pitch and yaw (euler_zyx's inverse)."""
    return (axis_angle(np.array([0, 0, 1.0]), yaw) @ axis_angle(np.array([0, 1.0, 0]), pitch)
            @ axis_angle(np.array([1.0, 0, 0]), roll))


def orthonormal(r: np.ndarray) -> np.ndarray:
    """r made a rotation again, against the rounding that products of rotations accumulate:
    its columns by Gram-Schmidt (x kept, y made orthogonal to it, z = x cross y)."""
    x = r[:, 0] / np.sqrt(r[:, 0] @ r[:, 0])
    y = r[:, 1] - (x @ r[:, 1]) * x
    y = y / np.sqrt(y @ y)
    return np.column_stack([x, y, cross(x, y)])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (numpy's np.cross costs ten times these few products)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])
