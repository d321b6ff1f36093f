"""--constants FILE.toml for the experiments (fig10, fig7, tune): a table of constants per
controller name, over the registry's defaults, checked by building each before any run."""

from __future__ import annotations

from pathlib import Path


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
