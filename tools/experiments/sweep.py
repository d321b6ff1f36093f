"""sweep: a grid of peg-board trials over world and controller parameters (`sea experiment
sweep`), each trial the daemon on the embedded planar snake as in fig10, the results in a store
that a rerun resumes (store.py) and `sea experiment report` reads (sweep_report.py).

A grid is a TOML file (`--grid FILE`) or command-line options (`--axis`, `--controllers`,
`--trials`, `--seed`, `--time`); the command line wins where both say something:

    controllers = ["serpenoid", "three-windows"]   # registry names (fig10's seven if left out)
    boards = 10             # random boards per cell: seeds seed, seed + 1, ...
    seed = 3000
    time = 30.0             # s per trial, the 2 s ramp-in included
    physics = "planar"      # or "mujoco": the boards' 3-D twins (tools.experiments.physics)
    [axes]                  # each a list of values; the grid is every combination
    spacing = [0.15, 0.25, 0.4]
    peg_friction = [0.0, 0.1, 0.3]
    [constants.three-windows]                      # a controller's constants, for every cell
    K = 5.0

The axes (AXES): the random board's mean peg spacing and its pegs' radius, and the
sleeve-to-peg and ground Coulomb friction. A trial's metrics are fig10's, from
sim.world.progress. Each row records the physics it ran in (`param.physics`). The friction offset
F_offset of the compliant controllers is fig10's calibrated
one, scaled with the ground's friction where that is an axis: the offset stands for the ground's
Coulomb drag on the shape, which is proportional to the coefficient.
"""

from __future__ import annotations

import itertools
import math
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from controller.registry import describe
from sim.world.pegs import PEG_RADIUS, SPACING
from sim.physics.planar.world import GROUND_FRICTION

from . import physics
from .calibrate import load_offsets
from .fig10 import CONTROLLERS, RAMP, _ended, trial_metrics
from .trial import Trial
from .session import daemon_run, held_at
from .sweep_store import AXES, METRICS, PARAMS, results  # noqa: F401 (the sweep's store)


TIME = 30.0
SEED = 3000


@dataclass
class Grid:
    controllers: tuple[str, ...] = CONTROLLERS
    axes: dict[str, list[float]] = field(default_factory=dict)
    boards: int = 10
    seed: int = SEED
    time: float = TIME
    constants: dict[str, dict[str, float]] = field(default_factory=dict)
    physics: str = "planar"
    contact_time: float | None = None  # s, the 3-D contacts' softness (None: MuJoCo's)
    heading: float | None = None  # deg: every controller holds it (controller.heading)

    def cells(self) -> list[dict[str, float]]:
        """Every combination of the axes' values, in order (one empty cell with no axes)."""
        names = list(self.axes)
        return [dict(zip(names, values))
                for values in itertools.product(*(self.axes[n] for n in names))]

    def check(self) -> None:
        if self.boards < 1:
            raise ValueError(f"boards must be at least 1, not {self.boards}")
        if not self.time > RAMP:
            raise ValueError(f"time must be longer than the {RAMP:g} s ramp-in, not {self.time:g}")
        if not self.controllers or len(set(self.controllers)) != len(self.controllers):
            raise ValueError(f"controllers must name each one once: {list(self.controllers)}")
        for c in self.controllers:
            if describe(c).robot != "snake18":
                raise ValueError(f"controller {c} is a {describe(c).robot} controller")
        for c in self.constants:
            if c not in self.controllers:
                raise ValueError(f"[constants.{c}]: {c} is not among the controllers")
        for name, values in self.axes.items():
            axis = AXES.get(name)
            if axis is None:
                raise ValueError(f"unknown axis {name!r}; axes: {', '.join(AXES)}")
            if not values or len(set(values)) != len(values):
                raise ValueError(f"axis {name}: give distinct values, not {values}")
            for v in values:
                if not (isinstance(v, (int, float)) and axis.low < v <= axis.high):
                    raise ValueError(f"axis {name} ({axis.about}): {v!r} is outside "
                                     f"({axis.low:g}, {axis.high:g}]")


def load_grid(path: str | None, opts) -> Grid:
    """The grid from a TOML file and the command line (which wins)."""
    raw: dict = {}
    if path:
        try:
            raw = tomllib.loads(Path(path).read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ValueError(f"--grid {path}: {exc}") from None
        unknown = set(raw) - {"controllers", "boards", "seed", "time", "axes", "constants",
                              "physics", "contact_time", "heading"}
        if unknown:
            raise ValueError(f"--grid {path}: unknown key(s) {sorted(unknown)}")
    grid = Grid(controllers=tuple(raw.get("controllers", CONTROLLERS)),
                axes={k: [float(v) for v in vs] for k, vs in raw.get("axes", {}).items()},
                boards=int(raw.get("boards", 10)), seed=int(raw.get("seed", SEED)),
                time=float(raw.get("time", TIME)),
                constants={c: dict(v) for c, v in raw.get("constants", {}).items()},
                physics=str(raw.get("physics", "planar")),
                contact_time=raw.get("contact_time"),
                heading=None if raw.get("heading") is None else float(raw["heading"]))
    if getattr(opts, "heading", None) is not None:
        grid.heading = float(opts.heading)
    if getattr(opts, "controllers", None):
        grid.controllers = tuple(n.strip() for n in opts.controllers.split(",") if n.strip())
    for spec in getattr(opts, "axis", None) or []:
        name, eq, values = spec.partition("=")
        try:
            grid.axes[name.strip()] = [float(v) for v in values.split(",")]
        except ValueError:
            eq = ""
        if not eq:
            raise ValueError(f"--axis {spec!r}: expected NAME=V1,V2,... (axes: "
                             f"{', '.join(AXES)})")
    if getattr(opts, "trials", None):
        grid.boards = opts.trials
    if getattr(opts, "seed", None) is not None:
        grid.seed = opts.seed
    if getattr(opts, "time", None):
        grid.time = opts.time
    if getattr(opts, "physics", None):
        grid.physics = opts.physics
    if getattr(opts, "contact_time", None) is not None:
        grid.contact_time = opts.contact_time
    physics.twin("free", grid.physics)  # one of PHYSICS, or a clear error now
    if grid.contact_time is not None:  # the command line's checks
        physics.checked_contact_time(grid.physics, float(grid.contact_time))
    grid.check()
    return grid


def grid_toml(grid: Grid) -> str:
    """The grid as run, in the --grid file's form (kept beside the results for the report)."""
    lines = [f"controllers = {list(grid.controllers)!r}".replace("'", '"'),
             f"boards = {grid.boards}", f"seed = {grid.seed}", f"time = {grid.time!r}",
             f'physics = "{grid.physics}"']
    if grid.contact_time is not None:
        lines.append(f"contact_time = {float(grid.contact_time)!r}")
    if grid.heading is not None:
        lines.append(f"heading = {float(grid.heading)!r}")
    lines += ["", "[axes]"]
    lines += [f"{k} = {[float(v) for v in vs]!r}" for k, vs in grid.axes.items()]
    for c, constants in grid.constants.items():
        lines += ["", f'[constants."{c}"]'] + [f"{k} = {float(v)!r}" for k, v in constants.items()]
    return "\n".join(lines) + "\n"


def cell_name(cell: dict[str, float]) -> str:
    return ",".join(f"{k}={v:g}" for k, v in cell.items()) or "defaults"


def trial_key(params: dict) -> str:
    cell = {k: params[k] for k in AXES if params.get(k) is not None}
    constants = ",".join(f"{k}={v:g}" for k, v in sorted(params["constants"].items()))
    name = params["controller"] + (f"[{constants}]" if constants else "")
    engine = physics.folder_suffix(params.get("physics") or "planar", params.get("contact_time"))
    if params.get("heading") is not None:  # held: a trial of its own
        name += f"+heading{params['heading']:g}"
    return f"{name}/{cell_name(cell)}/seed{params['seed']}{engine}"


def grid_trials(grid: Grid, out: str, experiment: str = "sweep") -> list[Trial]:
    """One trial per cell, controller and board: the boards are the same for every
    controller in a cell, so their results pair."""
    trials = []
    for cell in grid.cells():
        for seed in range(grid.seed, grid.seed + grid.boards):
            for c in grid.controllers:
                params = {"controller": c, "seed": seed, "time": grid.time,
                          **{a: cell.get(a) for a in AXES},
                          "constants": dict(grid.constants.get(c, {})),
                          "physics": grid.physics, "contact_time": grid.contact_time,
                          "heading": grid.heading}
                trials.append(Trial(experiment, trial_key(params), params, out,
                                    seconds=grid.time))
    return trials


def trials(opts) -> list[Trial]:
    return grid_trials(load_grid(getattr(opts, "grid", None), opts), str(opts.out))


def world_of(p: dict) -> tuple[str, dict]:
    """(the world spec, the backend's options) of a trial's parameters."""
    spacing = p.get("spacing") or SPACING
    radius = p.get("peg_radius") or PEG_RADIUS
    options = {k: p[k] for k in ("peg_friction", "ground_friction") if p.get(k) is not None}
    options.update(physics.world_options(p))
    board = f"pegs:{p['seed']}:{spacing:g}:{radius:g}"
    return physics.twin(board, p.get("physics") or "planar"), options


def constants_of(p: dict) -> dict:
    """The controller's constants: the calibrated friction offset (scaled with the ground's
    friction), then the trial's own."""
    c = p["controller"]
    offsets = load_offsets()
    out = {}
    if c in offsets:
        scale = (p.get("ground_friction") or GROUND_FRICTION) / GROUND_FRICTION
        out["friction_offset"] = offsets[c] * scale
    out.update(p["constants"])
    return out


def run(trial: Trial) -> dict:
    p = trial.params
    world, options = world_of(p)
    keep = Path(trial.out) / "logs" if p.get("keep_logs") else None
    with tempfile.TemporaryDirectory() as tmp:
        folder = keep or Path(tmp)
        log = folder / (trial.key.replace("/", "__") + ".mcap")
        heading = p.get("heading")
        s = daemon_run(p["controller"], constants_of(p), world, p["time"] - RAMP, log,
                       ramp=RAMP, until=_ended, world_options=options,
                       wrap=held_at(None if heading is None else math.radians(heading)))
        metrics = trial_metrics(s, log)
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in metrics.items()}
