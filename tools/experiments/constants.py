"""What an experiment's command line chooses to run: --controllers (fig10, fig7), names
checked against the registry before any run, and --constants FILE.toml (fig10, fig7, tune), a
table of constants per controller name over the registry's defaults, checked by building
each."""

from __future__ import annotations

from pathlib import Path


def controllers_of(opts, default: tuple[str, ...], own: tuple[str, ...] = ()) -> tuple[str, ...]:
    """`default`, or --controllers: comma-separated snake18 registry names, or names of the
    experiment's `own` runs; a hexapod controller, an unknown name or one named twice is a
    ValueError."""
    if not getattr(opts, "controllers", None):
        return tuple(default)
    from controller.registry import describe
    names = tuple(n.strip() for n in opts.controllers.split(",") if n.strip())
    for n in names:
        if n not in own and describe(n).robot != "snake18":
            raise ValueError(f"--controllers: {n} is a {describe(n).robot} controller")
    if len(set(names)) != len(names):
        raise ValueError(f"--controllers: {opts.controllers!r} names one twice")
    return names


def constants_of(opts) -> dict[str, dict]:
    """--constants FILE.toml: a table of constants per controller name, over the registry's
    defaults and the calibrated friction offset, e.g. `[serpenoid]` / `eta = 1.0`."""
    path = getattr(opts, "constants", None)
    if not path:
        return {}
    from controller.registry import build, parse_toml
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ValueError(f"--constants {path}: cannot read it ({exc.strerror})") from None
    tables = parse_toml(text, path)
    for name, table in tables.items():
        if not isinstance(table, dict):
            raise ValueError(f"--constants {path}: {name} must be a table ([{name}])")
        try:
            build(name, table)  # an unknown controller, key or value: named now
        except ValueError as exc:
            raise ValueError(f"--constants {path}: [{name}]: {exc}") from None
    return tables  # tables of controllers the run does not have are left unused
