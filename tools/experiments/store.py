"""The results store of a sweep: one CSV row per finished trial, appended as each finishes,
which a later run of the same sweep reads to skip what is done.

Why CSV and not Parquet: a row is appended and flushed the moment its trial finishes, so a
killed sweep loses only the trials in flight, and nothing has to be rewritten. Parquet files
cannot be appended to in place (a sweep would leave one file per trial or rewrite the file),
and pyarrow would add some 150 MB to the install. Every tool reads CSV: pandas, R, a
spreadsheet, `sea experiment report`.

Columns: `key`, `engine` (local or ray), `version` (the code's, tools.version), `wall_s`,
`error` (empty for a trial that ran), then `param.NAME` for each parameter and `metric.NAME`
for each metric. Cells hold numbers as Python writes them (floats round-trip exactly), text as
is, lists and mappings as JSON, None as nothing. A trial whose row holds an error is not done:
the next run tries it again.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import version

FIXED = ("key", "engine", "version", "wall_s", "error")


class StoreError(ValueError):
    """The store cannot be used for this sweep (another sweep's columns, a broken file)."""


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return json.dumps(value)
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value
    return json.dumps(value, sort_keys=True)


def _value(cell: str) -> Any:
    if cell == "":
        return None
    if cell[0] in "[{" or cell in ("true", "false"):
        return json.loads(cell)
    for kind in (int, float):
        try:
            return kind(cell)
        except ValueError:
            pass
    return cell


class ResultStore:
    """`path` (a CSV file) for trials with these parameter and metric names."""

    def __init__(self, path: str | Path, params: Sequence[str], metrics: Sequence[str]):
        self.path = Path(path)
        self.header = list(FIXED) + [f"param.{p}" for p in params] + \
            [f"metric.{m}" for m in metrics]
        self.params, self.metrics = list(params), list(metrics)
        if self.path.exists() and self.path.stat().st_size:
            self._check_header()

    def _check_header(self) -> None:
        with open(self.path, newline="") as f:
            first = next(csv.reader(f), None)
        if first != self.header:
            raise StoreError(f"{self.path} holds the results of another sweep (its columns: "
                             f"{', '.join(first or [])}); give this one another --out")

    def rows(self) -> list[dict]:
        """Every complete row, as {column: value}; a last line cut short by a kill is left out."""
        if not self.path.exists():
            return []
        out = []
        with open(self.path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            for cells in reader:
                if len(cells) == len(header):
                    out.append({h: _value(c) for h, c in zip(header, cells)})
        return out

    def done(self) -> dict[str, dict]:
        """The rows of the trials that finished without an error, by key (the last, if twice)."""
        return {r["key"]: r for r in self.rows() if r["error"] is None}

    def append(self, key: str, params: dict, metrics: dict | None, *, engine: str,
               wall_s: float, error: str | None = None) -> None:
        """One trial's row, written and flushed to disk at once."""
        metrics = metrics or {}
        cells = [key, engine, version(), wall_s, error] + [params.get(p) for p in self.params] \
            + [metrics.get(m) for m in self.metrics]
        buf = io.StringIO()
        csv.writer(buf).writerow([_cell(c) for c in cells])
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists() or not self.path.stat().st_size
        self._mend()
        with open(self.path, "a", newline="") as f:
            if new:
                csv.writer(f).writerow(self.header)
            f.write(buf.getvalue())
            f.flush()
            os.fsync(f.fileno())

    def _mend(self) -> None:
        """Cut a last line that a kill left half written, so the next row starts its own."""
        if not self.path.exists() or not self.path.stat().st_size:
            return
        with open(self.path, "rb+") as f:
            f.seek(-1, os.SEEK_END)
            if f.read(1) == b"\n":
                return
            data = f.seek(0) or f.read()
            f.truncate(data.rfind(b"\n") + 1)
