"""`sea experiment report DIR`: a sweep's tables and figures, rebuilt from its results store
alone (DIR/results.csv, and DIR/grid.toml for the axes' order).

Per cell of the grid and per controller, on the boards where both it and the open-loop
serpenoid ran:
- the open loop's stall fraction (the share of its trials that stalled, sim.world.progress);
- each controller's cycles per metre over the open loop's on the same board (section VI's
  metric, fewer is better: 0.8 means it needed a fifth fewer cycles to cover a metre), as the
  median of the per-board ratios; and the sign-flip permutation test of the mean log ratio
  (stats.paired_permutation), a cell marked where p < ALPHA. A board where either run covered
  no distance (no cycles per metre) counts in neither.

- each controller's progress per cycle along the entry direction (fig10's paired metric) less
  the open loop's on the same board, with the same test. Cycles per metre is over the path's
  length whichever way it went, so a snake that slides back tail first scores well on it; the
  progress says which way (docs/experiments.md, "The regime map").

Figures (matplotlib), for a grid of one or two axes: `stall.png` (the open loop's stall
fraction), `through.png` (every controller's share of trials through the pegs, the open
loop's too), `far_side.png` (the share that left past the far side), `relative_cycles_per_m.png` and `relative_progress.png` (one heatmap per
controller, the significant cells boxed). `report.json` holds the numbers.
"""

from __future__ import annotations

import itertools
import json
import math
import tomllib
from pathlib import Path

import numpy as np

from .stats import paired_permutation
from .sweep_store import AXES, results

REFERENCE = "serpenoid"
ALPHA = 0.05


def load_rows(folder: Path) -> list[dict]:
    path = folder / "results.csv"
    if not path.exists():
        raise ValueError(f"{folder}: no results.csv (not a sweep's folder?)")
    return list(results(folder).done().values())


def axes_of(folder: Path, rows: list[dict]) -> dict[str, list[float]]:
    """The grid's axes and their values, in the grid's order (from grid.toml when it is there,
    else from the rows)."""
    grid = folder / "grid.toml"
    if grid.exists():
        axes = tomllib.loads(grid.read_text()).get("axes", {})
        return {k: [float(v) for v in vs] for k, vs in axes.items()}
    return {a: sorted({r[f"param.{a}"] for r in rows}) for a in AXES
            if any(r[f"param.{a}"] is not None for r in rows)}


def cell_of(row: dict, axes) -> tuple:
    return tuple(row[f"param.{a}"] for a in axes)


def summarise(rows: list[dict], axes: dict[str, list[float]]) -> dict:
    controllers = sorted({r["param.controller"] for r in rows})
    by = {}
    for r in rows:
        by[(cell_of(r, axes), r["param.controller"], r["param.seed"])] = r
    cells = [tuple(c) for c in _product(list(axes.values()))]
    out = {"axes": axes, "controllers": controllers, "cells": []}
    for cell in cells:
        entry = {"cell": dict(zip(axes, cell)), "controllers": {}}
        seeds = sorted({s for (c, _, s) in by if c == cell})
        ref = [by.get((cell, REFERENCE, s)) for s in seeds]
        done_ref = [r for r in ref if r is not None]
        entry["open_loop_trials"] = len(done_ref)
        entry["open_loop_stall_fraction"] = (
            float(np.mean([bool(r["metric.stalled"]) for r in done_ref])) if done_ref else None)
        for c in controllers:
            runs = [by.get((cell, c, s)) for s in seeds]
            pairs = [(x["metric.cycles_per_m"], y["metric.cycles_per_m"])
                     for x, y in zip(runs, ref) if x is not None and y is not None
                     and _positive(x["metric.cycles_per_m"])
                     and _positive(y["metric.cycles_per_m"])]
            done = [x for x in runs if x is not None]
            stats = {"trials": len(done), "pairs": len(pairs),
                     "stall_fraction": float(np.mean([bool(x["metric.stalled"]) for x in done]))
                     if done else None,
                     "through_fraction": float(np.mean([x["metric.outcome"] == "through"
                                                         for x in done])) if done else None,
                     "far_side_fraction": float(np.mean([x.get("metric.exit") == "far"
                                                          for x in done])) if done else None,
                     "cycles_per_m_median": _median([x["metric.cycles_per_m"] for x in done])}
            if c != REFERENCE and len(pairs) >= 2:
                logs = np.log([a / b for a, b in pairs])
                mean, p = paired_permutation(logs, np.zeros(len(logs)))
                stats.update(relative_median=float(np.exp(np.median(logs))),
                             relative_geometric_mean=float(np.exp(mean)), p_two_sided=p,
                             significant=p < ALPHA,
                             better_on=int((logs < 0).sum()))
            forward = [(_rate(x), _rate(y)) for x, y in zip(runs, ref)
                       if x is not None and y is not None]
            stats["progress_per_cycle_mean"] = (float(np.mean([_rate(x) for x in done]))
                                                if done else None)
            if c != REFERENCE and len(forward) >= 2:
                d, p = paired_permutation([a for a, _ in forward], [b for _, b in forward])
                stats.update(progress_difference=d, progress_p=p, progress_significant=p < ALPHA,
                             further_on=int(sum(a > b for a, b in forward)))
            entry["controllers"][c] = stats
        out["cells"].append(entry)
    return out


def _product(values: list[list[float]]) -> list[tuple]:
    return list(itertools.product(*values))  # one empty cell for no axes


def _scaled(x, scale: float):
    return None if x is None else x * scale


def _positive(x) -> bool:
    return x is not None and math.isfinite(x) and x > 0


def _rate(row: dict) -> float:
    """Progress per cycle along the entry direction, m (a trial with no whole cycle: 0)."""
    return row["metric.progress_per_cycle_m"] or 0.0


def _median(xs) -> float | None:
    v = [x for x in xs if _positive(x)]
    return float(np.median(v)) if v else None


PANELS = (  # file, statistic, its significance, title, colour map, log scale, format, caption
    ("relative_cycles_per_m.png", "relative_median", "significant", "cycles/m over open loop",
     "RdBu_r", True, "{:.2f}", "median paired ratio of cycles per metre (below 1: fewer "
     "cycles per metre of path, whichever way it went)"),
    ("relative_progress.png", "progress_difference", "progress_significant",
     "progress/cycle minus open loop's, cm", "RdBu", False, "{:+.1f}",
     "mean paired difference in progress per cycle along the entry direction (above 0: "
     "further in than the open loop)"),
)


class _Heatmaps:
    """Heatmaps over the grid's one or two axes, rows the first axis."""

    def __init__(self, summary: dict, folder: Path):
        import matplotlib
        matplotlib.use("Agg")
        self.summary, self.folder = summary, folder
        self.names = list(summary["axes"])
        self.rows = summary["axes"][self.names[0]]
        self.cols = summary["axes"][self.names[1]] if len(self.names) == 2 else [None]

    def at(self, cell: dict) -> tuple[int, int]:
        return (self.rows.index(cell[self.names[0]]),
                self.cols.index(cell[self.names[1]]) if len(self.names) == 2 else 0)

    def grid(self, value) -> np.ndarray:
        g = np.full((len(self.rows), len(self.cols)), np.nan)
        for e in self.summary["cells"]:
            v = value(e)
            g[self.at(e["cell"])] = np.nan if v is None else v
        return g

    def frame(self, ax, title: str) -> None:
        ax.set_title(title, fontsize=9)
        ax.set_yticks(range(len(self.rows)), [f"{v:g}" for v in self.rows])
        ax.set_ylabel(self.names[0])
        if len(self.names) == 2:
            ax.set_xticks(range(len(self.cols)), [f"{v:g}" for v in self.cols])
            ax.set_xlabel(self.names[1])
        else:
            ax.set_xticks([])

    def save(self, fig, name: str) -> str:
        import matplotlib.pyplot as plt
        fig.tight_layout()
        path = self.folder / name
        fig.savefig(path, dpi=120)
        plt.close(fig)
        return str(path)

    def stall(self) -> str:
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(4.5, 3.6))
        g = self.grid(lambda e: e["open_loop_stall_fraction"])
        im = ax.imshow(g, origin="lower", cmap="viridis", vmin=0, vmax=1, aspect="auto")
        for (i, j), v in np.ndenumerate(g):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.1f}", ha="center", va="center", fontsize=7, color="w")
        self.frame(ax, "open-loop serpenoid: stall fraction")
        fig.colorbar(im, ax=ax)
        return self.save(fig, "stall.png")

    @staticmethod
    def panels(count: int):
        """A figure of `count` heatmap panels, three to a row: (figure, their axes); the
        row's spare axes are hidden."""
        import matplotlib.pyplot as plt
        cols = min(3, count)
        nrows = math.ceil(count / cols)
        fig, axs = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.4 * nrows), squeeze=False)
        flat = [ax for row in axs for ax in row]
        for ax in flat[count:]:
            ax.axis("off")
        return fig, flat[:count]

    def share(self, controllers: list[str], key: str = "through_fraction",
              label: str = "through", name: str = "through.png") -> str:
        """Each controller's share of trials through the pegs (or past their far side,
        `key` far_side_fraction), a heatmap each."""
        fig, axes = self.panels(len(controllers))
        for ax, c in zip(axes, controllers):
            g = self.grid(lambda e: e["controllers"].get(c, {}).get(key))
            im = ax.imshow(g, origin="lower", cmap="viridis", vmin=0, vmax=1, aspect="auto")
            for (i, j), v in np.ndenumerate(g):
                if np.isfinite(v):
                    ax.text(j, i, f"{v:.1f}", ha="center", va="center", fontsize=7, color="w")
            self.frame(ax, f"{c}: {label}")
            fig.colorbar(im, ax=ax)
        return self.save(fig, name)

    def panel(self, others: list[str], spec: tuple) -> str:
        from matplotlib.colors import LogNorm, Normalize
        from matplotlib.patches import Rectangle
        name, key, mark, title, cmap, log, fmt, caption = spec
        scale = 1.0 if log else 100.0
        if log:
            norm = LogNorm(vmin=0.5, vmax=2.0)
        else:
            lim = max([abs(e["controllers"].get(c, {}).get(key) or 0) * scale
                       for e in self.summary["cells"] for c in others] + [1e-3])
            norm = Normalize(-lim, lim)
        fig, axes = self.panels(len(others))
        for ax, c in zip(axes, others):
            stats = lambda e: e["controllers"].get(c, {})  # noqa: E731
            g = self.grid(lambda e: _scaled(stats(e).get(key), scale))
            im = ax.imshow(g, origin="lower", cmap=cmap, norm=norm, aspect="auto")
            for e in self.summary["cells"]:
                st = stats(e)
                if st.get(key) is None:
                    continue
                i, j = self.at(e["cell"])
                ax.text(j, i, fmt.format(st[key] * scale), ha="center", va="center", fontsize=7)
                if st.get(mark):
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, lw=2, ec="k"))
            self.frame(ax, f"{c}: {title}")
            fig.colorbar(im, ax=ax)
        fig.suptitle(f"{caption}; boxed: p < {ALPHA:g}", fontsize=9)
        return self.save(fig, name)


def figures(summary: dict, folder: Path) -> list[str]:
    """The heatmaps, for one or two axes (none otherwise)."""
    if not 1 <= len(summary["axes"]) <= 2:
        return []
    maps = _Heatmaps(summary, folder)
    others = [c for c in summary["controllers"] if c != REFERENCE]
    shares = [maps.share(summary["controllers"]),
              maps.share(summary["controllers"], "far_side_fraction", "past the far side",
                         "far_side.png")]
    return [maps.stall(), *shares] + (
        [maps.panel(others, spec) for spec in PANELS] if others else [])


def report(folder: str | Path) -> dict:
    folder = Path(folder)
    rows = load_rows(folder)
    if not rows:
        raise ValueError(f"{folder}/results.csv holds no finished trial")
    summary = summarise(rows, axes_of(folder, rows))
    summary["experiment"] = "sweep"
    summary["trials"] = len(rows)
    summary["files"] = figures(summary, folder)
    (folder / "report.json").write_text(json.dumps(summary, indent=1))
    summary["files"].append(str(folder / "report.json"))
    return summary
