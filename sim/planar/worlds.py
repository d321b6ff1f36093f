"""World specs for the command line: `free`, `pegs:SEED[:SPACING[:RADIUS]]`,
`lattice:SPACING[:JITTER]`, `hex:SPACING[:JITTER]` (metres; a jittered lattice moves each peg by
up to JITTER x spacing)."""

from __future__ import annotations

from .pegs import PEG_RADIUS, SPACING, PegArray, free, lattice, random_board

HELP = ("free | pegs:SEED[:SPACING[:RADIUS]] (random board) | lattice:SPACING[:JITTER] "
        "(square) | hex:SPACING[:JITTER]")


def parse_world(spec: str) -> PegArray:
    kind, _, rest = spec.partition(":")
    args = rest.split(":") if rest else []
    try:
        if kind == "free" and not args:
            return free()
        if kind == "pegs" and 1 <= len(args) <= 3:
            spacing = float(args[1]) if len(args) >= 2 else SPACING
            radius = float(args[2]) if len(args) == 3 else PEG_RADIUS
            return random_board(int(args[0]), spacing, radius=radius)
        if kind in ("lattice", "hex") and 1 <= len(args) <= 2:
            jitter = float(args[1]) if len(args) == 2 else 0.0
            return lattice(float(args[0]), "square" if kind == "lattice" else "hex",
                           jitter=jitter)
    except ValueError as exc:
        raise ValueError(f"world {spec!r}: {exc}") from None
    raise ValueError(f"world {spec!r}: expected {HELP}")
