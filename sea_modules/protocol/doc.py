"""Markdown tables of the frame table and the registers, for docs/protocol.md.

    python -m sea_modules.protocol.doc          # rewrite the generated part of docs/protocol.md
    python -m sea_modules.protocol.doc --check  # exit 1 if it is out of date
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .frames import FRAMES, READINGS
from .generated import write_or_check
from .layout import TYPES
from .registers import REGISTERS

DOC = Path(__file__).resolve().parents[2] / "docs" / "protocol.md"
BEGIN, END = "<!-- generated: frames -->", "<!-- end generated -->"


def _num(x: float) -> str:
    return np.format_float_positional(float(x), trim="-", precision=7)


def _rows(fields, offset: int, case: str = "") -> tuple[list[str], int]:
    rows = []
    for f in fields:
        size = np.dtype(TYPES[f.type][0]).itemsize
        if not f.name.startswith("_"):
            if f.choices:
                rng = ", ".join(f"{k} {v}" for k, v in sorted(f.choices.items()))
            else:
                rng = f"{_num(f.minimum)} .. {_num(f.maximum)}"
                if f.keep is not None:
                    rng += f"; raw {f.keep} = keep"
            rows.append(f"| {case} | {offset}..{offset + size - 1} | `{f.name}` | {f.type} | "
                        f"{_num(f.scale)} | {f.unit} | {rng} | {f.comment} |")
        else:
            rows.append(f"| {case} | {offset}..{offset + size - 1} | reserved (0) | {f.type} "
                        "| | | | |")
        offset += size
    return rows, offset


def tables() -> str:
    out = []
    for spec in FRAMES:
        ids = {"fixed": f"0x{spec.base_id:03X}", "node": f"0x{spec.base_id:03X} + node",
               "group": f"0x{spec.base_id:03X} + group"}[spec.addressing]
        out += [f"### {spec.name} ({ids}, {spec.length} bytes, {spec.sender} sends)", "",
                spec.comment[:1].upper() + spec.comment[1:] + ".", "",
                "| case | bytes | field | type | scale | unit | range | meaning |",
                "|---|---|---|---|---|---|---|---|"]
        rows, offset = _rows(spec.fields, 0)
        out += rows
        if spec.mux is not None and spec.mux.default is not None:  # register-valued frames
            out.append(f"| | {offset}..{offset + 3} | value | per register | | | "
                       "| see the register table |")
        elif spec.mux is not None:
            for key, tail in spec.mux.cases.items():
                out += _rows(tail, offset, f"{spec.mux.selector} {int(key)}")[0]
        out.append("")
    out += ["### Per-cycle readings", "",
            "What a module reports at a SYNC, by name: the host's feedback has a column of each "
            "(docs/observation.md).", "",
            "| reading | frame | fields | unit | scale | axes | a module may lack it | "
            "scheduled by | meaning |", "|---|---|---|---|---|---|---|---|---|"]
    for r in READINGS:
        out.append(f"| `{r.name}` | {r.frame.name} | {', '.join(r.fields)} | {r.unit} | "
                   f"{_num(r.scale)} | {r.axes} | {'yes' if r.optional else 'no'} | "
                   f"{r.divider or 'every SYNC'} | {r.comment} |")
    out += ["", "### Registers", "",
            "| address | name | type | scale | unit | accepted range | power-on | access | "
            "since | meaning |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in REGISTERS:
        f = r.field
        rng = (", ".join(f"{k} {v}" for k, v in sorted(f.choices.items())) if f.choices
               else f"{_num(f.minimum)} .. {_num(f.maximum)}")
        out.append(f"| 0x{r.address:04X} | `{r.name}` | {f.type} | {_num(f.scale)} | {f.unit} | "
                   f"{rng} | {_num(r.default)} | {'rw' if r.writable else 'ro'} | "
                   f"v1.{r.since} | {f.comment} |")
    return "\n".join(out) + "\n"


def render(doc: str) -> str:
    head, rest = doc.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n\n{tables()}\n{END}{tail}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sea_modules.protocol.doc")
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    return write_or_check(DOC, render(DOC.read_text()), "python -m sea_modules.protocol.doc",
                          args.check)

if __name__ == "__main__":
    sys.exit(main())
