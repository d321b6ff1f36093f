"""Controllers by name, built from a table of constants (a TOML file or a dict).

    from controller.registry import build, from_toml
    ctl = build("three-windows", {"omega": 0.0, "stiffness": 8.0})
    ctl = from_toml("nine.toml")      # controller = "nine-windows" plus constants
    ctl = from_toml_text('controller = "cpg"')

Every name takes the wave constants (eta = 1.5, amplitude A0 = 1, omega = 1 by default, the
paper's section VI values) and its own compliance constants; `describe(name)` lists them with
their defaults. An unknown name or key, or a bad value, is a ValueError that names it and
lists what is valid.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .compliance import ShapeAdmittance, ShapeForce
from .cpg import CPGController, LampreyCPG, fit_serpenoid
from .interface import Controller
from .registry_parts import (DMP, FRICTION, SPECS, WAVE, WINDOWS, Key, dmp_of,
                             in_plane_joints, mask, register)
from .shape_controller import ShapeController
from .shapes import (HexapodLegs, HexapodStance, LinearSerpenoid, Serpenoid, TwistedWindows,
                     WindowedSerpenoid, in_plane)


def available() -> list[str]:
    return list(SPECS)


def describe(name: str) -> Spec:
    try:
        return SPECS[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; valid: {', '.join(SPECS)}") from None


def build(name: str, constants: Mapping[str, Any] | None = None) -> Controller:
    """The controller `name` with `constants` over its defaults."""
    spec = describe(name)
    values = {k: key.default for k, key in spec.keys.items()}
    for k, v in (constants or {}).items():
        if k not in spec.keys:
            raise ValueError(f"unknown key {k!r} for controller {name!r}; valid keys: "
                             f"{', '.join(sorted(spec.keys))}")
        values[k] = _check(name, k, spec.keys[k].kind, v)
    ctl = spec.make(values)
    ctl.name, ctl.robot = name, spec.robot
    ctl.omega = float(values.get("omega", 0.0))  # the wave's frequency, for cycles counted in runs
    return ctl


def from_toml(path: str | Path) -> Controller:
    """Build from a TOML file with `controller = "NAME"` and constants."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read it ({exc.strerror})") from None
    return from_toml_text(text, str(path))


def from_toml_text(text: str, origin: str = "TOML") -> Controller:
    """Build from TOML text with `controller = "NAME"` and constants."""
    return from_table(parse_toml(text, origin), origin)


def parse_toml(text: str, origin: str = "TOML") -> dict[str, Any]:
    """TOML text as a table; a syntax error is a ValueError naming `origin` and the line."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{origin}: {exc}") from None


def from_table(table: Mapping[str, Any], origin: str = "TOML") -> Controller:
    """Build from a parsed table with `controller = "NAME"` and constants."""
    table = dict(table)
    if "controller" not in table:
        raise ValueError(f"{origin}: no `controller = \"NAME\"` (valid: {', '.join(SPECS)})")
    name = table.pop("controller")
    if not isinstance(name, str):
        raise ValueError(f"{origin}: controller must be a name in quotes, got {name!r}")
    return build(name, table)


def _check(name: str, key: str, kind: str, value: Any) -> Any:
    def bad(what: str):
        return ValueError(f"{name}: {key} must be {what}, got {value!r}")

    def number(x):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or math.isnan(x):
            raise bad("a number" if kind == "number" else "a number or a list of numbers")
        return float(x)

    if kind == "number":
        return number(value)
    if kind == "numbers":
        return [number(x) for x in value] if isinstance(value, list) else number(value)
    if kind == "count":
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise bad("a positive whole number")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if kind == "names":
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            raise bad("a list of parameter names")
        return value
    raise AssertionError(kind)


def _windowed(v: dict, n_windows: int, first_centre: float | None) -> ShapeController:
    first = v["first_centre"] if v["first_centre"] is not None else first_centre
    shape = WindowedSerpenoid(in_plane_joints(v), v["eta"], v["omega"], n_windows, v["psi"],
                              amplitude=v["amplitude"], first_centre=first,
                              normalise=v["normalise"])
    dmp = dmp_of(v, shape, list(shape.names), friction_offset=v["friction_offset"])
    return ShapeController(in_plane(shape, v["modules"]), dmp)


@register("serpenoid", "snake18", "open-loop serpenoid, eq. (11)", WAVE)
def _serpenoid(v):
    shape = Serpenoid(in_plane_joints(v), v["eta"], v["omega"], v["amplitude"])
    return ShapeController(in_plane(shape, v["modules"]))


@register("whole-body-admittance", "snake18",
           "amplitude compliance of eq. (12) through shape-space admittance, eq. (9) (Fig. 2)",
           WAVE, {
               "joint_mass": Key(0.01, "numbers", "M_d of eq. (2), one value or one per module"),
               "joint_stiffness": Key(1.0, "numbers", "K_d of eq. (2), one value or one per module"),
               "joint_damping": Key(None, "numbers", "B_d of eq. (2); default from the ratio"),
               "joint_damping_ratio": Key(1.0, "numbers", "B_d = 2 zeta sqrt(K_d M_d)"),
               "lower": DMP["lower"], "upper": DMP["upper"],
               "compliant": Key(None, "names", "compliant parameters (default A1, A2)"),
           })
def _whole_body(v):
    n = in_plane_joints(v)
    shape = LinearSerpenoid(n, v["eta"], v["omega"], v["amplitude"])
    adm = ShapeAdmittance(shape.n_params, v["modules"], joint_mass=v["joint_mass"],
                          joint_stiffness=v["joint_stiffness"], joint_damping=v["joint_damping"],
                          joint_damping_ratio=None if v["joint_damping"] is not None
                          else v["joint_damping_ratio"],
                          compliant=mask(v, shape, ["A1", "A2"]),
                          lower=v["lower"], upper=v["upper"])
    return ShapeController(in_plane(shape, v["modules"]), adm)


@register("single-amplitude", "snake18",
           "whole-body amplitude A of eq. (11) compliant through the DMP, eq. (10)",
           WAVE, DMP, FRICTION)
def _single(v):
    shape = Serpenoid(in_plane_joints(v), v["eta"], v["omega"], v["amplitude"])
    dmp = dmp_of(v, shape, ["A"], friction_offset=v["friction_offset"])
    return ShapeController(in_plane(shape, v["modules"]), dmp)


@register("three-windows", "snake18",
           "three travelling windows on the curvature peaks, eqs. (13)-(16), DMP (10)",
           WAVE, WINDOWS, DMP, FRICTION)
def _three(v):
    return _windowed(v, 3, None)


@register("six-windows", "snake18",
           "six travelling windows on the curvature peaks and zeros from the head",
           WAVE, WINDOWS, DMP, FRICTION)
def _six(v):
    return _windowed(v, 6, 0.0)


@register("nine-windows", "snake18",
           "one travelling window per in-plane joint, starting on the head joint",
           WAVE, WINDOWS, DMP, FRICTION)
def _nine(v):
    return _windowed(v, in_plane_joints(v), 0.0)


CPG = {
    "coupling": Key(2.0, "number", "phase coupling weight w between neighbours, 1/s"),
    "mass": DMP["mass"], "stiffness": DMP["stiffness"], "damping": DMP["damping"],
    "damping_ratio": DMP["damping_ratio"],
}


def _cpg(v: dict, force: bool) -> CPGController:
    n = in_plane_joints(v)
    nominal = Serpenoid(n, v["eta"], v["omega"], v["amplitude"])
    if v["omega"] == 0:
        raise ValueError("omega: a CPG oscillates; it needs omega != 0")
    t = np.linspace(0.0, 2 * np.pi / abs(v["omega"]), 64, endpoint=False)
    samples = np.array([nominal.theta(nominal.sigma0, ti) for ti in t])
    amplitude, phase = fit_serpenoid(samples, t, v["omega"])
    lag = np.angle(np.exp(1j * np.diff(phase)))
    try:
        cpg = LampreyCPG(n, v["omega"], lag, amplitude, coupling=v["coupling"], mass=v["mass"],
                         stiffness=v["stiffness"], damping=v["damping"],
                         damping_ratio=None if v["damping"] is not None else v["damping_ratio"],
                         phase0=phase)
        law = ShapeForce(n, offset=v["friction_offset"]) if force else None
    except ValueError as exc:
        raise ValueError(f"{exc} (the CPG has {n} amplitudes r1..r{n})") from None
    return CPGController(cpg, v["modules"], np.arange(0, v["modules"], 2), law)


@register("cpg", "snake18", "lamprey-like CPG, one oscillator per in-plane joint (section VI)",
           WAVE, CPG)
def _cpg_plain(v):
    return _cpg(v, force=False)


@register("cpg-force", "snake18",
           "the CPG with the nine-window controller's amplitude force (section VI)",
           WAVE, CPG, FRICTION)
def _cpg_force(v):
    return _cpg(v, force=True)


@register("torsional-windows", "snake18",
           "three twisting windows, eqs. (17)-(18), phi_k compliant through the DMP (Figs. 6, 7)",
           WAVE, WINDOWS, DMP, {"n_windows": Key(3, "count", "number of windows W")})
def _torsional(v):
    shape = TwistedWindows(v["modules"], v["eta"], v["omega"], v["n_windows"], v["psi"],
                           amplitude=v["amplitude"], first_centre=v["first_centre"],
                           normalise=v["normalise"])
    phis = [n for n in shape.names if n.startswith("phi")]
    return ShapeController(shape, dmp_of(v, shape, phis))


@register("hexapod-anti-compliant", "hexapod12",
           "leg amplitudes of section V, anti-compliant with gravity feed-forward (Fig. 9)",
           {"amplitude": Key(0.5, "numbers", "nominal leg amplitude A_i, rad, per leg"),
            "beta": Key([1.0, -1.0], "numbers", "leg basis (proximal, distal)"),
            "gravity": Key(0.0, "numbers", "F_g: J^T tau_ext in the nominal stance, per leg"),
            "anti": Key(True, "bool", "F_sigma = F_g - J^T tau_ext (false: J^T tau_ext - F_g)")},
           DMP)
def _hexapod(v):
    shape = HexapodLegs(6, v["amplitude"], v["beta"])
    dmp = dmp_of(v, shape, list(shape.names), gravity=v["gravity"], anti=v["anti"])
    return ShapeController(shape, dmp)


@register("hexapod-level", "hexapod12",
           "eq. (19)'s legs by body height H and roll R (left legs H - R, right H + R), R "
           "anti-compliant with gravity feed-forward: Fig. 9's leveling",
           {"height": Key(0.5, "number", "nominal leg amplitude H, rad"),
            "beta": Key([1.0, -1.0], "numbers", "leg basis (proximal, distal)"),
            "gravity": Key(0.0, "numbers", "F_g: J^T tau_ext in the nominal stance, for (H, R)"),
            "anti": Key(True, "bool", "F_sigma = F_g - J^T tau_ext (false: J^T tau_ext - F_g)")},
           {**DMP, "stiffness": Key(0.1, "numbers", "K of eq. (10), per parameter"),
            "compliant": Key(None, "names", "the compliant parameters (default R)")})
def _hexapod_level(v):
    shape = HexapodStance(height=v["height"], beta=v["beta"])
    dmp = dmp_of(v, shape, ["R"], gravity=v["gravity"], anti=v["anti"])
    return ShapeController(shape, dmp)


# The traversal gaits of issue 30 register themselves from their own module.
from . import registry_traversal  # noqa: E402,F401
