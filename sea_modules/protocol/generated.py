"""What the generators of the frame table share: write a file, or check that it is up to date
(`python -m sea_modules.protocol.dbc`, `.doc`, `.c_header`)."""

from __future__ import annotations

import sys
from pathlib import Path


def write_or_check(path: Path, text: str, command: str, check: bool) -> int:
    """With `check`, 0 when `path` holds `text`, else 1 and a line saying what to run;
    otherwise write it. The exit code of the generator's command."""
    if check:
        current = path.read_text() if path.exists() else ""
        if current != text:
            print(f"{path} is out of date: run {command}", file=sys.stderr)
            return 1
        print(f"{path} is up to date")
        return 0
    path.write_text(text)
    print(f"wrote {path} ({len(text)} bytes)")
    return 0
