"""Pictures of the planar snake among its pegs: a PNG snapshot, a PNG strip of moments, and an
animated GIF of a run (matplotlib, headless)."""

from __future__ import annotations

from collections.abc import Callable

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...world.pegs import PegArray


@dataclass(frozen=True)
class Frame:
    time: float
    modules: np.ndarray  # (18, 2) module centres, head first
    com: np.ndarray  # (2,)


def _matplotlib():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def draw(ax, pegs: PegArray, frame: Frame, path: np.ndarray | None = None) -> None:
    """The pegs, the centre-of-mass path so far, and the snake (head marked)."""
    from matplotlib.patches import Circle
    for c in pegs.centres:
        ax.add_patch(Circle(tuple(c), pegs.radius, color="0.55"))
    if path is not None and len(path) > 1:
        ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=1, alpha=0.7)
    m = frame.modules
    ax.plot(m[:, 0], m[:, 1], color="tab:green", lw=4, solid_capstyle="round")
    ax.plot(*m[0], "o", color="tab:red", ms=5)
    ax.set_title(f"t = {frame.time:.1f} s", fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _limits(ax, pegs: PegArray, frames: Sequence[Frame]) -> None:
    pts = [f.modules for f in frames] + ([pegs.centres] if len(pegs) else [])
    allp = np.vstack(pts)
    lo, hi = allp.min(0) - 0.1, allp.max(0) + 0.1
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])


def _save(plt, fig, out: str | Path, dpi: int) -> Path:
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return Path(out)


def snapshot(out: str | Path, pegs: PegArray, frame: Frame, path: np.ndarray | None = None) -> Path:
    plt = _matplotlib()
    fig, ax = plt.subplots(figsize=(8, 5))
    draw(ax, pegs, frame, path)
    _limits(ax, pegs, [frame])
    return _save(plt, fig, out, 110)


def strip(out: str | Path, pegs: PegArray, frames: Sequence[Frame], panels: int = 4) -> Path:
    """`panels` moments of a run side by side (first, evenly spaced, last)."""
    if not frames:
        raise ValueError("no frames to draw")
    plt = _matplotlib()
    pick = [frames[int(i)] for i in np.linspace(0, len(frames) - 1, min(panels, len(frames)))]
    fig, axes = plt.subplots(1, len(pick), figsize=(4 * len(pick), 3.6), squeeze=False)
    coms = np.array([f.com for f in frames])
    for ax, f in zip(axes[0], pick):
        upto = coms[: frames.index(f) + 1]
        draw(ax, pegs, f, upto)
        _limits(ax, pegs, frames)
    return _save(plt, fig, out, 100)


def animate(out: str | Path, pegs: PegArray, frames: Sequence[Frame], fps: int = 10,
            progress: Callable[[int, int], None] | None = None) -> Path:
    """An animated GIF (Pillow, which matplotlib already needs); `progress(done, total)` is
    called as the frames are drawn."""
    if not frames:
        raise ValueError("no frames to draw")
    plt = _matplotlib()
    from matplotlib.animation import FuncAnimation, PillowWriter
    fig, ax = plt.subplots(figsize=(7, 4.5))
    coms = np.array([f.com for f in frames])

    def show(i):
        ax.clear()
        draw(ax, pegs, frames[i], coms[: i + 1])
        _limits(ax, pegs, frames)

    anim = FuncAnimation(fig, show, frames=len(frames))
    anim.save(str(out), writer=PillowWriter(fps=fps),
              progress_callback=(lambda i, n: progress(i + 1, n)) if progress else None)
    plt.close(fig)
    return Path(out)
