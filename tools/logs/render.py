"""Pictures of a run from its log's `/scene` (`foxglove.SceneUpdate`, read back as dicts by
`tools.logs.reader.read_messages`): what Foxglove's 3-D panel shows, drawn with matplotlib for a
machine without Foxglove. One renderer for every world: the planar ones seen from above, the
3-D ones in perspective, from the same primitives (cubes, cylinders, spheres, lines).

The scene is rebuilt as Foxglove does: each update replaces the entities it names (by id), so
the pegs and rocks sent once a second stay between their repeats. Over it (`Overlay`): the head
(module 1) marked in every panel, the start pose, the centre of mass once a wave period (the
points sim.world.progress measures between), and a goal with its reach where there is one.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

VIEWS = ("top", "3d")


@dataclass(frozen=True)
class Shot:
    time: float
    entities: dict  # id: the entity's dict, as of this moment


@dataclass(frozen=True)
class Overlay:
    """What a picture shows beside the scene: all optional; points in the world frame, m."""
    start: np.ndarray | None = None  # (N, 2 or 3) module centres at the start, head first
    com_samples: np.ndarray | None = None  # (K, 2) the centre of mass once a wave period
    com_times: np.ndarray | None = None  # (K,) s: when; a moment shows those up to it
    goal: tuple[float, float] | None = None
    goal_reach: float = 0.0  # m: the goal counts as reached within it
    note: str = ""  # under the last panel's title (a GIF: beside each), e.g. "reached at 13.5 s"
    hull: np.ndarray | None = None  # (H, 2) the pegs' convex hull, in order: the trial's edge
    heading: dict | None = None  # "t" (s) and deg series: "estimate", "target", "truth"


HEAD = "module 1"  # the scene's name for the head module (sim's module 0: head first)


def shots(updates: Iterable[tuple[float, dict]]) -> list[Shot]:
    """The scene after each update."""
    state: dict[str, dict] = {}
    out = []
    for t, update in updates:
        for d in update.get("deletions", []):
            if d.get("type") in ("ALL", 1):
                state.clear()
            else:
                state.pop(d.get("id", ""), None)
        for e in update.get("entities", []):
            state[e["id"]] = e
        out.append(Shot(t, dict(state)))
    return out


def _quat(p: dict) -> np.ndarray:
    o = p.get("orientation", {})
    return np.array([o.get("w", 1.0), o.get("x", 0.0), o.get("y", 0.0), o.get("z", 0.0)])


def _rot(q: np.ndarray) -> np.ndarray:
    """The rotation matrix of a quaternion (w, x, y, z)."""
    w, x, y, z = q / (np.linalg.norm(q) or 1.0)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _vec(d: dict, keys=("x", "y", "z")) -> np.ndarray:
    return np.array([float(d.get(k, 0.0)) for k in keys])


def _colour(prim: dict) -> tuple:
    c = prim.get("color", {})
    return (c.get("r", 0.5), c.get("g", 0.5), c.get("b", 0.5), c.get("a", 1.0) or 1.0)


def _corners(prim: dict) -> np.ndarray:
    """(8, 3) corners of a primitive's box (a cube, or the box around a cylinder)."""
    pose, half = prim.get("pose", {}), _vec(prim.get("size", {})) / 2
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    return _vec(pose.get("position", {})) + (signs * half) @ _rot(_quat(pose)).T


def _turn(o, a, b) -> float:
    """The z of (a - o) x (b - o): positive for a left turn."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2-D points, in order (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 9))))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out
    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def peg_hull(shot: Shot) -> np.ndarray | None:
    """The convex hull of the standing cylinders' centres (a peg board's pegs; the hull a
    trial's end is judged on, sim.world.pegs), or None where there are fewer than three."""
    centres = []
    for eid, e in shot.entities.items():
        if eid.startswith("module"):
            continue
        for prim in e.get("cylinders", []):
            a, b, d = _cylinder_ends(prim)
            if np.hypot(*(b - a)[:2]) < 1e-3 * d:
                centres.append(a[:2])
    return _hull(np.array(centres)) if len(centres) >= 3 else None


def _cylinder_ends(prim: dict) -> tuple[np.ndarray, np.ndarray, float]:
    pose = prim.get("pose", {})
    size = _vec(prim.get("size", {}))
    axis = _rot(_quat(pose))[:, 2] * size[2] / 2
    centre = _vec(pose.get("position", {}))
    return centre - axis, centre + axis, float(max(size[0], size[1]))


def bounds(shot_list: Sequence[Shot], robot_only: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) corners of everything drawn (or of the robot alone), m."""
    pts = []
    for s in shot_list:
        for eid, e in s.entities.items():
            if robot_only and not (eid.startswith("module") or eid == "trunk"):
                continue
            for kind in ("cubes", "cylinders", "spheres"):
                for prim in e.get(kind, []):
                    pts.append(_corners(prim))
    if not pts:
        return np.zeros(3), np.ones(3)
    allp = np.vstack(pts)
    return allp.min(0), allp.max(0)


def draw_top(ax, shot: Shot) -> None:
    """The scene seen from above (x right, y up)."""
    from matplotlib.patches import Circle, Polygon
    for eid, e in sorted(shot.entities.items(), key=lambda kv: kv[0].startswith("module")):
        for prim in e.get("cubes", []):
            ax.add_patch(Polygon(_hull(_corners(prim)[:, :2]), closed=True, color=_colour(prim)))
        for prim in e.get("cylinders", []):
            a, b, d = _cylinder_ends(prim)
            if np.hypot(*(b - a)[:2]) < 1e-3 * d:  # standing up: its footprint is a disc
                ax.add_patch(Circle(tuple(a[:2]), d / 2, color=_colour(prim)))
            else:
                ax.add_patch(Polygon(_hull(_corners(prim)[:, :2]), closed=True,
                                     color=_colour(prim)))
        for prim in e.get("spheres", []):
            c = _vec(prim.get("pose", {}).get("position", {}))
            ax.add_patch(Circle(tuple(c[:2]), float(_vec(prim.get("size", {}))[0]) / 2,
                                color=_colour(prim)))
        for line in e.get("lines", []):
            p = np.array([_vec(q) for q in line.get("points", [])])
            if len(p) > 1:
                ax.plot(p[:, 0], p[:, 1], color=_colour(line), lw=1, alpha=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_3d(ax, shot: Shot, box: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """The scene in perspective: boxes as shaded faces, cylinders as thick segments; only the
    solids inside `box` (low, high corners), which matplotlib's 3-D axes do not clip."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]

    def inside(c: np.ndarray) -> bool:
        return box is None or bool(((c >= box[0]) & (c <= box[1]))[:, :2].all())
    for e in shot.entities.values():
        for prim in e.get("cubes", []):
            c = _corners(prim)
            if not inside(c):
                continue
            ax.add_collection3d(Poly3DCollection([c[list(f)] for f in faces],
                                                 facecolor=_colour(prim), edgecolor="0.3",
                                                 linewidth=0.3))
        for prim in e.get("cylinders", []):
            a, b, d = _cylinder_ends(prim)
            ax.plot(*zip(a, b), color=_colour(prim), lw=max(1.5, d * 120),
                    solid_capstyle="round")
        for prim in e.get("spheres", []):
            c = _vec(prim.get("pose", {}).get("position", {}))
            ax.scatter(*c, color=_colour(prim), s=12)
        for line in e.get("lines", []):
            p = np.array([_vec(q) for q in line.get("points", [])])
            if len(p) > 1:
                ax.plot(p[:, 0], p[:, 1], p[:, 2], color=_colour(line), lw=1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def _head(shot: Shot) -> np.ndarray | None:
    """The head module's centre, from its first solid."""
    e = shot.entities.get(HEAD, {})
    for kind in ("cylinders", "cubes", "spheres"):
        for prim in e.get(kind, []):
            return _vec(prim.get("pose", {}).get("position", {}))
    return None


def draw_overlay(ax, view: str, shot: Shot, overlay: Overlay, legend: bool) -> None:
    """The head, the start pose, the centre of mass's period samples and the goal."""
    def xyz(p: np.ndarray) -> list:
        p = np.atleast_2d(p)
        cols = [p[:, 0], p[:, 1]]
        return cols if view == "top" else cols + [p[:, 2] if p.shape[1] > 2 else
                                                   np.zeros(len(p))]
    if overlay.start is not None and len(overlay.start):
        ax.plot(*xyz(overlay.start), color="0.45", lw=1, ls="--", label="start pose")
        ax.plot(*xyz(overlay.start[:1]), "o", mfc="none", mec="0.45", ms=6)
    com = overlay.com_samples
    if com is not None and overlay.com_times is not None:
        com = com[np.asarray(overlay.com_times) <= shot.time + 1e-9]
    if com is not None and len(com):
        ax.plot(*xyz(com), "-o", color="tab:blue", ms=3, lw=0.8,
                label="centre of mass, once a period")
    if overlay.goal is not None:
        gx, gy = overlay.goal
        ax.plot(*xyz(np.array([[gx, gy]])), "*", color="tab:green", ms=12, label="goal")
        if overlay.goal_reach > 0 and view == "top":
            from matplotlib.patches import Circle
            ax.add_patch(Circle((gx, gy), overlay.goal_reach, fill=False, color="tab:green",
                                ls=":"))
    if overlay.hull is not None and len(overlay.hull) > 2 and view == "top":
        ring = np.vstack([overlay.hull, overlay.hull[:1]])
        ax.plot(ring[:, 0], ring[:, 1], color="0.3", lw=0.8, ls=":", label="pegs' hull")
    head = _head(shot)
    if head is not None:
        ax.plot(*xyz(head[None, :]), "^", color="tab:red", ms=7, mec="k", mew=0.5,
                label="head")
    if legend:
        ax.legend(loc="upper left", fontsize=6, framealpha=0.8)


def draw_heading(ax, series: dict) -> None:
    """The heading over the run (deg): the commanded one, the host's estimate (the body's
    mean axis, from the IMUs) and the simulator's truth of the same axis, a second measure."""
    t = np.asarray(series["t"], dtype=float)
    for key, style, label in (("target", dict(color="k", ls="--", lw=1), "commanded"),
                              ("truth", dict(color="0.6", lw=2.5), "truth (simulator)"),
                              ("estimate", dict(color="tab:red", lw=1), "estimate (IMUs)")):
        y = series.get(key)
        if y is not None and len(y) == len(t):
            ax.plot(t, y, label=label, **style)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("heading (deg)")
    ax.set_title("the body's heading", fontsize=9)
    ax.legend(loc="best", fontsize=6, framealpha=0.8)
    ax.grid(alpha=0.3)


def _frame_axes(ax, view: str, low: np.ndarray, high: np.ndarray) -> None:
    margin = 0.1
    if view == "top":
        ax.set_xlim(low[0] - margin, high[0] + margin)
        ax.set_ylim(low[1] - margin, high[1] + margin)
        return
    lo, hi = _cube(low, high)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))  # metres the same length on every axis
    ax.set_zticks(np.round([lo[2], hi[2]], 2))
    ax.tick_params(labelsize=7)
    ax.view_init(elev=40, azim=-60)


def _cube(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 3-D view's box: square in x and y around the robot's reach, from the floor up."""
    mid, span = (low + high) / 2, float(max((high - low)[:2].max(), 0.3))
    top = max(0.15, float(high[2]) + 0.05)
    return (np.array([mid[0] - span / 2, mid[1] - span / 2, min(0.0, float(low[2]))]),
            np.array([mid[0] + span / 2, mid[1] + span / 2, top]))


def _draw(ax, view: str, shot: Shot, low: np.ndarray, high: np.ndarray) -> None:
    if view == "top":
        draw_top(ax, shot)
    else:
        draw_3d(ax, shot, _cube(low, high))
    _frame_axes(ax, view, low, high)


def _figure(view: str, panels: int, size: tuple[float, float], plots: int = 0):
    """A row of `panels` views of the world and, after them, `plots` plain plots."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = panels + plots
    fig = plt.figure(figsize=(size[0] * n, size[1]))
    axes = [fig.add_subplot(1, n, i + 1, **({"projection": "3d"} if view == "3d" and i < panels
                                             else {}))
            for i in range(n)]
    return plt, fig, axes


def _limits(view: str, shot_list: Sequence[Shot]) -> tuple[np.ndarray, np.ndarray]:
    """The robot's reach in the run; seen from above, the whole world too (a board's every
    peg), in 3-D the solids around the robot."""
    low, high = bounds(shot_list, robot_only=True)
    if view == "top":
        world_low, world_high = bounds(shot_list[:1])
        return np.minimum(low - 0.15, world_low), np.maximum(high + 0.15, world_high)
    low, high = low - [0.15, 0.15, 0.0], high + [0.15, 0.15, 0.0]
    low[2] = min(0.0, float(bounds(shot_list[:1])[0][2]))  # a platform sunk in the floor
    return low, high


def _reach(view: str, shot_list: Sequence[Shot], overlay: Overlay
           ) -> tuple[np.ndarray, np.ndarray]:
    """The picture's extent: the robot's reach, and the goal's where there is one."""
    low, high = _limits(view, shot_list)
    if overlay.goal is not None:
        g = np.array([*overlay.goal, 0.0])[:len(low)]
        pad = overlay.goal_reach + 0.1
        low[:2], high[:2] = np.minimum(low[:2], g[:2] - pad), np.maximum(high[:2], g[:2] + pad)
    return low, high


def strip(out: str | Path, shot_list: Sequence[Shot], view: str, title: str = "",
          panels: int = 4, overlay: Overlay = Overlay()) -> Path:
    """`panels` moments of the run side by side (first, evenly spaced, last), with the
    overlay: a PNG."""
    if not shot_list:
        raise ValueError("no /scene messages to draw")
    pick = [shot_list[int(i)] for i in np.linspace(0, len(shot_list) - 1,
                                                    min(panels, len(shot_list)))]
    extra = overlay.heading is not None
    plt, fig, axes = _figure(view, len(pick), (4.2, 3.8) if view == "top" else (4.6, 4.2),
                             plots=extra)
    low, high = _reach(view, shot_list, overlay)
    for i, (ax, s) in enumerate(zip(axes, pick)):
        _draw(ax, view, s, low, high)
        draw_overlay(ax, view, s, overlay, legend=i == 0)
        note = f"\n{overlay.note}" if overlay.note and i == len(pick) - 1 else ""
        ax.set_title(f"{title}t = {s.time:.1f} s{note}", fontsize=9)
    if extra:
        draw_heading(axes[-1], overlay.heading)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return Path(out)


def animate(out: str | Path, shot_list: Sequence[Shot], view: str, title: str = "",
            fps: int = 10, progress: Callable[[int, int], None] | None = None,
            overlay: Overlay = Overlay()) -> Path:
    """An animated GIF (Pillow, which matplotlib already needs), with the overlay."""
    if not shot_list:
        raise ValueError("no /scene messages to draw")
    from matplotlib.animation import FuncAnimation, PillowWriter
    plt, fig, (ax,) = _figure(view, 1, (7, 4.5) if view == "top" else (6.4, 5.2))
    low, high = _reach(view, shot_list, overlay)

    def show(i):
        ax.clear()
        _draw(ax, view, shot_list[i], low, high)
        draw_overlay(ax, view, shot_list[i], overlay, legend=True)
        note = f"  ({overlay.note})" if overlay.note else ""
        ax.set_title(f"{title}t = {shot_list[i].time:.1f} s{note}", fontsize=9)

    anim = FuncAnimation(fig, show, frames=len(shot_list))
    anim.save(str(out), writer=PillowWriter(fps=fps),
              progress_callback=(lambda i, n: progress(i + 1, n)) if progress else None)
    plt.close(fig)
    return Path(out)
