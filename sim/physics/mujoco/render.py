"""Pictures of the 3-D worlds: MuJoCo's offscreen renderer where the machine has OpenGL, and a
matplotlib projection of the bodies where it has not, so every run can leave a picture.

Offscreen rendering needs `pip install 'shape-compliance[render]'` (PyOpenGL) and
MUJOCO_GL=egl (or osmesa) in the environment before MuJoCo is first imported; `sea` sets
MUJOCO_GL=egl itself when it is unset. Without them, or when the GL context cannot be made,
`picture` draws the fallback and says why.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np


def picture(backend, path: str | Path, *, width: int = 640, height: int = 480,
            azimuth: float = 135.0, elevation: float = -25.0, distance: float = 1.6) -> str:
    """Save a PNG of the backend's world now; returns how it was made ("mujoco offscreen",
    or "matplotlib projection: REASON")."""
    path = Path(path)
    try:
        renderer = mujoco.Renderer(backend.model, height, width)
    except Exception as exc:  # no PyOpenGL, no GL context, MUJOCO_GL unset or unusable
        reason = str(exc).splitlines()[0][:120]
        projection(backend, path)
        return f"matplotlib projection: {reason}"
    try:
        camera = mujoco.MjvCamera()
        camera.lookat[:] = backend.centre_of_mass()
        camera.azimuth, camera.elevation, camera.distance = azimuth, elevation, distance
        renderer.update_scene(backend.data, camera=camera)
        image = renderer.render()
    finally:
        renderer.close()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.imsave(path, image)
    return "mujoco offscreen"


def projection(backend, path: Path) -> None:
    """Every geom of the model as points in 3-D axes: boxes by their corners, capsules and
    spheres by their centres, the robot's modules joined in order."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    model, data = backend.model, backend.data
    fig = plt.figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot(projection="3d")
    for g in range(model.ngeom):
        kind = model.geom_type[g]
        if kind == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        centre, rot = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            half = model.geom_size[g]
            signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
            corners = centre + (signs * half) @ rot.T
            for a in range(8):
                for b in range(a + 1, 8):
                    if np.sum(signs[a] != signs[b]) == 1:  # an edge of the box
                        ax.plot(*zip(corners[a], corners[b]), color="0.45", lw=0.6)
    modules = backend.module_positions()
    ax.plot(*modules.T, "-o", color="tab:orange", ms=4, lw=2)
    ax.set_xlabel("x, m")
    ax.set_ylabel("y, m")
    ax.set_zlabel("z, m")
    mid = modules.mean(axis=0)
    span = max(0.3, float(np.ptp(modules, axis=0).max()))
    ax.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
    ax.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
    ax.set_zlim(0.0, span / 2)
    ax.set_title(f"{backend.spec.name} at t = {backend.time:.1f} s (no OpenGL: projection)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
