"""What a registry entry is, and the parts entries share: the keys an entry takes (`Key`),
the entry (`Spec`) in the one table `SPECS` that `register` fills, the key groups most snake
controllers take, and the compliant mask and shape-space DMP (eq. 10) built from a table's
values. controller.registry builds from them; its entries and registry_traversal's register
here."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .compliance import ShapeDMP
from .interface import Controller
from .shapes import ShapeFunction


@dataclass(frozen=True)
class Key:
    default: Any
    kind: str  # "number", "numbers" (one or a list), "count", "bool", "names"
    doc: str


WAVE = {
    "eta": Key(1.5, "number", "spatial frequency: waves along the body (eq. 11)"),
    "amplitude": Key(1.0, "number", "nominal amplitude A0, rad (eq. 11)"),
    "omega": Key(1.0, "number", "temporal frequency, rad/s (eq. 11)"),
    "modules": Key(18, "count", "modules on the bus; the planar shape uses every other one"),
}
DMP = {
    "mass": Key(0.05, "numbers", "M of eq. (10), per parameter"),
    "stiffness": Key(5.0, "numbers", "K of eq. (10), per parameter"),
    "damping": Key(None, "numbers", "B of eq. (10); default from damping_ratio"),
    "damping_ratio": Key(1.0, "numbers", "B = 2 zeta sqrt(K M) when damping is not given"),
    "lower": Key(-math.inf, "numbers", "lower limit on sigma_d"),
    "upper": Key(math.inf, "numbers", "upper limit on sigma_d"),
    "compliant": Key(None, "names", "the compliant parameters (default: the controller's)"),
}
FRICTION = {"friction_offset": Key(0.0, "numbers",
                                   "F_offset of section VI: F_sigma = J^T tau_ext - F_offset")}
WINDOWS = {
    "psi": Key(math.pi / 6, "number", "window width psi (eq. 14)"),
    "first_centre": Key(None, "number", "mu_1 at t = 0 (default: the paper's placement)"),
    "normalise": Key(True, "bool", "scale eq. (14) so equal A_j = A0 give an envelope of A0"),
}


@dataclass(frozen=True)
class Spec:
    name: str
    robot: str
    summary: str
    keys: Mapping[str, Key]
    make: Callable[[dict[str, Any]], Controller]


SPECS: dict[str, Spec] = {}


def register(name: str, robot: str, summary: str, *groups: Mapping[str, Key]):
    keys: dict[str, Key] = {}
    for g in groups:
        keys.update(g)

    def wrap(fn):
        SPECS[name] = Spec(name, robot, summary, keys, fn)
        return fn
    return wrap


def mask(v: dict, shape: ShapeFunction, default: list[str]) -> np.ndarray:
    names = default if v["compliant"] is None else v["compliant"]
    unknown = [n for n in names if n not in shape.names]
    if unknown:
        raise ValueError(f"compliant: no parameter {', '.join(unknown)}; this shape has "
                         f"{', '.join(shape.names)}")
    return np.isin(np.array(shape.names), names)


def dmp_of(v: dict, shape: ShapeFunction, compliant: list[str], **extra) -> ShapeDMP:
    n = shape.n_params
    try:
        return ShapeDMP(n, mass=v["mass"], stiffness=v["stiffness"], damping=v["damping"],
                        damping_ratio=None if v["damping"] is not None else v["damping_ratio"],
                        compliant=mask(v, shape, compliant), lower=v["lower"], upper=v["upper"],
                        **extra)
    except ValueError as exc:
        raise ValueError(f"{exc} (this controller has {n} parameters: "
                         f"{', '.join(shape.names)})") from None


def in_plane_joints(v: dict) -> int:
    if v["modules"] % 2:
        raise ValueError(f"modules: an alternating snake has an even number, not {v['modules']}")
    return v["modules"] // 2
