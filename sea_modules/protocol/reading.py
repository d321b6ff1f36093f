"""A per-cycle reading, as the frame table declares it (frames.READINGS)."""

from __future__ import annotations

from dataclasses import dataclass

from .layout import FrameSpec


@dataclass(frozen=True)
class Reading:
    """One per-cycle reading of every module, as the frame table declares it: its name, the
    frame and fields that carry it (their unit and scale), the axes its values are in
    ("joint": one value about the joint's axis; "module": x, y, z of the module's own frame;
    "bits": a status byte), and whether a module may lack it. An optional reading's frames are
    scheduled by `divider`, a register (0 = off). Everything that handles readings by name (the
    driver's buffers and the feedback's columns, the simulated firmware, the logs' schemas, the
    DBC and docs/protocol.md) is built from these declarations (docs/observation.md)."""

    name: str
    frame: FrameSpec
    fields: tuple[str, ...]
    axes: str
    optional: bool = False
    divider: str | None = None
    comment: str = ""

    def __post_init__(self) -> None:
        kinds = {self.frame.field(n).type for n in self.fields}
        units = {self.frame.field(n).unit for n in self.fields}
        if len(kinds) != 1 or len(units) != 1:
            raise ValueError(f"reading {self.name}: its fields {self.fields} differ in type or "
                             "unit")
        if self.axes not in ("joint", "module", "bits"):
            raise ValueError(f"reading {self.name}: axes {self.axes!r}")
        if self.optional != (self.divider is not None):
            raise ValueError(f"reading {self.name}: an optional reading has a divider register, "
                             "a mandatory one none")

    @property
    def unit(self) -> str:
        return self.frame.field(self.fields[0]).unit

    @property
    def scale(self) -> float:
        return self.frame.field(self.fields[0]).scale

    @property
    def width(self) -> int:
        """Values per module: 1, or 3 for a vector."""
        return len(self.fields)
