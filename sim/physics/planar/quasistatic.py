"""A quasi-static resistive-force model of the planar snake: an independent check on the
simulator's floor (docs/simulator.md, "The floor's drift").

The body follows a given joint-angle history exactly. Inertia is neglected, so at every
instant the floor's forces on the body balance: no net force, no net moment. That fixes the
body's rigid velocity (V, Omega) given its shape velocity. The floor is the simulator's:
- a contact at each module's centre carrying its weight m g, and
- for the single-module head and tail links, the spin friction of a rod, mu m g L / 4.

Floors:
- `coulomb`, isotropic dry friction F_i = -mu m g v_i / |v_i|. The balancing velocity is the
  one that minimises the power dissipated, sum mu m g |v_i| (convex); solved by iteratively
  reweighted least squares.
- `regularised`, a rate-dependent sleeve law: Coulomb friction smoothed over a slip speed
  v_s, F_i = -mu m g v_i / sqrt(|v_i|^2 + v_s^2). Below v_s it acts like viscous drag,
  above it like Coulomb. The balancing velocity minimises sum mu m g sqrt(|v_i|^2 + v_s^2)
  (convex), by the same reweighting; the sampling interval `dt` now matters, since the law
  depends on the speed. v_s = 0 is `coulomb`.
- `viscous`, isotropic drag F_i = -c v_i, equal for every module: a linear problem. The
  force balance says sum v_i = 0, so the centre of mass (the modules' mean) cannot translate.
  That is exact, whatever the gait, and the simulator must reproduce it.

Isotropic friction does not depend on the heading, so the balance is solved in the head
link's frame for every step between samples at once (the rigid increment that takes the body
from one shape to the next), and the pose is accumulated afterwards. Nothing here
calls the physics engine: kinematics come from `sim.physics.planar.chain`.
"""

from __future__ import annotations

import numpy as np

from ...world.robots import SNAKE18, RobotSpec
from . import chain

EPS = 1e-9  # m: a contact that moved less than this in a step counts as this in the reweighting
ITERATIONS = 200


def _rows(theta: np.ndarray, spec: RobotSpec, layout: tuple[int, ...]):
    """Per sample step, each term's displacement as A x + b, x = (dx, dy, dphi) the head
    frame's rigid increment in its own axes: (T-1, terms, 2, 3) and (T-1, terms, 2). The
    terms are the module contacts, then a spin term for each single-module link (the planar
    layout's head and tail). The lever of the rotation is the shape at the step's middle; the
    spin terms use their first row."""
    r = chain.modules(theta, spec, layout)  # (T, 18, 2)
    mid, dr = (r[1:] + r[:-1]) / 2, np.diff(r, axis=0)
    T, n = dr.shape[:2]
    lone = [i for i, k in enumerate(layout) if k == 1]
    A = np.zeros((T, n + len(lone), 2, 3))
    b = np.zeros((T, n + len(lone), 2))
    A[:, :n, 0, 0] = A[:, :n, 1, 1] = 1.0
    A[:, :n, 0, 2], A[:, :n, 1, 2] = -mid[..., 1], mid[..., 0]  # dphi x r
    b[:, :n] = dr
    turned = np.concatenate([np.zeros(theta.shape[:-1] + (1,)), np.cumsum(theta, -1)], -1)
    for k, link in enumerate(lone):  # link i turns by dphi plus its joints' change ahead of it
        A[:, n + k, 0, 2] = 1.0
        b[:, n + k, 0] = np.diff(turned[:, link])
    return A, b


def body_steps(theta, floor: str = "coulomb", spec: RobotSpec = SNAKE18, mu: float = 0.25,
               drag: float = 1.0, layout: tuple[int, ...] | None = None,
               slip_speed: float = 0.0, dt: float | None = None) -> np.ndarray:
    """(T-1, 3): the head frame's rigid increment (dx, dy, dphi) between consecutive samples of
    a joint-angle history (T, joints) that balances the floor's forces (for dry friction the
    increment that dissipates least; the sampling interval drops out). `layout`: the body's
    links (sim.physics.planar.chain; the planar world's by default). `regularised` takes
    `slip_speed`
    (m/s) and `dt`, the samples' interval (s)."""
    theta = np.asarray(theta, dtype=float)
    layout = layout or chain.planar(spec)
    A, b = _rows(theta, spec, layout)
    n = spec.n_modules
    spins = A.shape[1] - n
    if floor == "viscous":
        weight = np.r_[np.full(n, drag), np.zeros(spins)]  # drag at the module centres only
        return _weighted_solve(_normal_terms(A, b), np.broadcast_to(weight, b.shape[:2]))
    if floor not in ("coulomb", "regularised"):
        raise ValueError(f"floor must be coulomb, regularised or viscous, not {floor!r}")
    smooth = np.zeros(n + spins)  # the slip (m, or rad for a spin) a sample step smooths over
    if floor == "regularised":
        if not slip_speed >= 0 or dt is None or not dt > 0:
            raise ValueError(f"the regularised floor needs slip_speed >= 0 and dt > 0, got "
                             f"{slip_speed} and {dt}")
        smooth[:n] = slip_speed * dt
        smooth[n:] = slip_speed * dt / (spec.module_length / 4)  # the same speed at the lever
    weight = np.full(n + spins, mu * spec.module_mass * 9.81)
    weight[n:] *= spec.module_length / 4  # the rods' spin friction torque
    normal = _normal_terms(A, b)  # the same every iteration: only the weights change
    x = _weighted_solve(normal, np.broadcast_to(weight, b.shape[:2]))
    for _ in range(ITERATIONS):
        moved = np.linalg.norm((A @ x[:, None, :, None])[..., 0] + b, axis=-1)
        x_new = _weighted_solve(normal, weight / np.maximum(np.hypot(moved, smooth), EPS))
        if np.max(np.abs(x_new - x)) < 1e-15:
            return x_new
        x = x_new
    return x


def _normal_terms(A, b):
    """Each term's A_k^T A_k (T, terms, 3, 3) and A_k^T b_k (T, terms, 3)."""
    At = np.swapaxes(A, -1, -2)
    return At @ A, (At @ b[..., None])[..., 0]


def _weighted_solve(normal, w):
    """argmin_x sum_k w_k |A_k x + b_k|^2 at every step, from the terms' normal equations."""
    AtA, Atb = normal
    M = np.einsum("tk,tkjl->tjl", w, AtA)
    rhs = -np.einsum("tk,tkj->tj", w, Atb)
    return np.linalg.solve(M, rhs[..., None])[..., 0]


def _rotate(heading: np.ndarray, v: np.ndarray) -> np.ndarray:
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], -1)


def centre_of_mass_path(theta, *, floor: str = "coulomb", spec: RobotSpec = SNAKE18,
                        pose=(0.0, 0.0, 0.0), layout: tuple[int, ...] | None = None,
                        **floor_options) -> np.ndarray:
    """(T, 2): the centre of mass (the modules' mean) in the world along a joint-angle history
    (T, joints), the head link's centre starting at pose (x, y, heading)."""
    theta = np.asarray(theta, dtype=float)
    layout = layout or chain.planar(spec)
    x = body_steps(theta, floor, spec, layout=layout, **floor_options)
    heading = pose[2] + np.concatenate([[0.0], np.cumsum(x[:, 2])])
    step = _rotate(heading[:-1] + x[:, 2] / 2, x[:, :2])  # in the world, at the mid heading
    origin = np.asarray(pose[:2], float) + np.concatenate([np.zeros((1, 2)), np.cumsum(step, 0)])
    return origin + _rotate(heading, chain.modules(theta, spec, layout).mean(-2))
