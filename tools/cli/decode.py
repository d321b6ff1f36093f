"""Frames decoded by cantools with the installed DBC (protocol v1: `sea bus dbc`), one line
each, as `python -m cantools decode --single-line` prints them: for `sea log candump --decode`
and `sea bus decode`, which work from the venv's path with nothing activated."""

from __future__ import annotations

import re
import sys
from collections.abc import Callable, Iterable

# a candump -L line: (time) interface ID#DATA
CANDUMP = re.compile(r"^\((?P<t>[0-9.]+)\)\s+(?P<iface>\S+)\s+"
                     r"(?P<id>[0-9A-Fa-f]+)#(?P<data>[0-9A-Fa-f]*)$")


def dbc_decoder():
    """(arbitration id, data) -> "NAME(signal: value unit, ...)" with cantools and the DBC."""
    from importlib.resources import files

    import cantools
    db = cantools.database.load_file(str(files("sea_modules") / "sea_modules.dbc"))

    def decode(fid: int, data: bytes) -> str:
        try:
            message = db.get_message_by_frame_id(fid)
        except KeyError:
            return f"Unknown frame id {fid} (0x{fid:x})"
        try:
            values = message.decode(data, decode_choices=True)
        except Exception as exc:  # noqa: BLE001 (cantools' own errors: a frame it refuses)
            return f"{message.name}: does not decode ({exc})"
        units = {sig.name: sig.unit for sig in message.signals}
        return message.name + "(" + ", ".join(
            f"{k}: {v}" + (f" {units[k]}" if units.get(k) and isinstance(v, (int, float))
                           else "")  # a choice's name has no unit, as cantools prints it
            for k, v in values.items()) + ")"
    return decode


def decode_lines(lines: Iterable[str], decode: Callable[[int, bytes], str], out=sys.stdout) -> int:
    """Each candump -L line with ` :: ` and its decoding; other lines as they are. Returns the
    frames decoded."""
    n = 0
    for line in lines:
        line = line.rstrip("\n")
        m = CANDUMP.match(line.strip())
        if m is None or len(m["data"]) % 2:
            out.write(line + "\n")
            continue
        out.write(f"{line} :: {decode(int(m['id'], 16), bytes.fromhex(m['data']))}\n")
        n += 1
    return n
