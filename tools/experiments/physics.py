"""Which engine a peg experiment runs in (issue 31): the planar world (pymunk), the default, or
its 3-D twin (MuJoCo), which holds the same pegs from the same generator and seed
(sim.world.pegs). fig10, sweep and goal take `--physics`, and with mujoco `--contact-time`, the 3-D
contacts' softness (sim.physics.mujoco.scene.CONTACT_TIME); their results record both."""

from __future__ import annotations

from sim.world import pegs

PHYSICS = ("planar", "mujoco")


def of(opts) -> str:
    """The engine the command's options ask for: `--physics`, planar by default."""
    physics = getattr(opts, "physics", None) or "planar"
    if physics not in PHYSICS:
        raise ValueError(f"--physics is one of {', '.join(PHYSICS)}, not {physics!r}")
    return physics


def twin(spec: str, physics: str) -> str:
    """The planar peg world `spec` (free, pegs:..., lattice:..., hex:...) in `physics`: itself,
    or its 3-D twin (free3d, pegs3d:..., ...)."""
    if physics == "planar":
        return spec
    if physics != "mujoco":
        raise ValueError(f"physics is one of {', '.join(PHYSICS)}, not {physics!r}")
    return pegs.twin(spec)


def contact_time_of(opts) -> float | None:
    """`--contact-time` (s), for the 3-D twins only; None: MuJoCo's default softness."""
    return checked_contact_time(of(opts), getattr(opts, "contact_time", None))


def checked_contact_time(physics: str, value: float | None) -> float | None:
    """A contact time for `physics` (a command line's or a sweep grid's), or ValueError."""
    if value is None:
        return None
    if physics != "mujoco":
        raise ValueError("--contact-time is for --physics mujoco (the planar contacts are rigid)")
    if not value > 0:
        raise ValueError(f"--contact-time must be positive, not {value:g}")
    return float(value)


def floor_drag_of(opts) -> float | None:
    """`--floor-drag` (N s/m a module): viscous drag added to the planar floor's Coulomb
    friction, the Coulomb-plus-viscous sleeve law of docs/simulator.md; None: none."""
    value = getattr(opts, "floor_drag", None)
    if value is None:
        return None
    if of(opts) != "planar":
        raise ValueError("--floor-drag is for the planar engine (its floor's ground_drag)")
    if not value >= 0:
        raise ValueError(f"--floor-drag must be 0 or more, not {value:g}")
    return float(value)


def world_options(params: dict) -> dict:
    """The backend options a trial's parameters ask for beyond its world spec."""
    out = {}
    if params.get("contact_time") is not None:
        out["contact_time"] = params["contact_time"]
    if params.get("floor_drag") is not None:
        out["ground_drag"] = params["floor_drag"]
    return out


def folder_suffix(physics: str, contact_time: float | None = None,
                  floor_drag: float | None = None) -> str:
    """What an experiment's results folder carries, so the engines' and floors' runs do not
    overwrite each other's: fig10, fig10-drag60, fig10-3d, fig10-3d-contact0.0005."""
    if physics == "planar":
        return "" if floor_drag is None else f"-drag{floor_drag:g}"
    return "-3d" + ("" if contact_time is None else f"-contact{contact_time:g}")
