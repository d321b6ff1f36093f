"""A run's world as Foxglove's well-known messages: `/scene` (`foxglove.SceneUpdate`), `/tf`
(`foxglove.FrameTransforms`) and `/com` (`foxglove.PoseInFrame`), built by the log writer from
the simulator's solids (sim/world/solids.py: plain data) and the `/world` samples' poses.

`/scene` holds:
- one entity per module, `module N`, its solids coloured by the module's joint torque (blue at
  rest, red at the module's peak torque), with the torque and the spring deflection as the
  entity's metadata (Foxglove shows them when the entity is clicked);
- `trunk`: the robot's moving solids that belong to no module (the hexapod's body);
- `platform`: the world's moving solids (the hexapod's rising slab);
- `world`: the fixed solids (pegs, rocks), and `com path`: the centre of mass's path so far.
The last two go out in the first update and again every `REPEAT` s of the run, so a viewer that
joins a live run late, or seeks in a file, has them within that time; entities keep their id,
so each update replaces the last.

`/tf` has `world` -> `body` (the trunk's first solid, or the head module's) and `world` ->
`module N` (each module's first solid); and, where the run estimates it (`/chassis`),
`world` -> `chassis`: the estimated virtual chassis, drawn at the centre of mass where the
simulator says where that is (at the origin on hardware), turned by the estimate alone (the
heading from the start's, the robot put down facing the world's x). Poses are (x, y, z, qw,
qx, qy, qz); Foxglove's quaternions are (x, y, z, w).
"""

from __future__ import annotations

import numpy as np
from foxglove.messages import (Color, CubePrimitive, CylinderPrimitive, FrameTransform,
                               FrameTransforms, KeyValuePair, LinePrimitive, Point3, Pose,
                               PoseInFrame, Quaternion, SceneEntity, SceneUpdate,
                               SpherePrimitive, Timestamp, Vector3)

REPEAT = 1.0  # s of the run between repeats of the fixed solids and the path
FRAME = "world"
FIXED_COLOUR = {"box": (0.55, 0.45, 0.35, 1.0), "cylinder": (0.55, 0.55, 0.55, 1.0),
                "sphere": (0.55, 0.55, 0.55, 1.0)}
TRUNK_COLOUR = (0.2, 0.3, 0.55, 1.0)
PATH_COLOUR = (0.12, 0.47, 0.71, 1.0)


def torque_colour(torque: float, peak: float) -> tuple[float, float, float, float]:
    """Blue at no torque to red at `peak` (or beyond), through purple."""
    f = min(1.0, abs(torque) / peak) if peak > 0 else 0.0
    return (0.15 + 0.8 * f, 0.3 * (1 - f), 0.85 * (1 - f) + 0.1, 1.0)


def _pose(p) -> Pose:
    return Pose(position=Vector3(x=p[0], y=p[1], z=p[2]),
                orientation=Quaternion(x=p[4], y=p[5], z=p[6], w=p[3]))


_FIELD = {"box": "cubes", "cylinder": "cylinders", "sphere": "spheres"}
_MAKE = {"box": CubePrimitive, "sphere": SpherePrimitive,
         "cylinder": lambda **kw: CylinderPrimitive(bottom_scale=1.0, top_scale=1.0, **kw)}


def _size(size) -> Vector3:
    return Vector3(x=size[0], y=size[1], z=size[2])


def _colour(c) -> Color:
    return Color(r=c[0], g=c[1], b=c[2], a=c[3])


def _primitives(solids) -> dict[str, list]:
    """SceneEntity's primitive fields from (kind, pose, size Vector3, Color) solids."""
    fields: dict[str, list] = {"cubes": [], "cylinders": [], "spheres": []}
    for kind, pose, size, colour in solids:
        fields[_FIELD[kind]].append(_MAKE[kind](pose=_pose(pose), size=size, color=colour))
    return fields


def _entity(eid: str, stamp: Timestamp, solids, metadata: dict | None = None) -> SceneEntity:
    """An entity from (kind, pose, size Vector3, Color) solids."""
    meta = [KeyValuePair(key=k, value=str(v)) for k, v in (metadata or {}).items()]
    return SceneEntity(timestamp=stamp, frame_id=FRAME, id=eid, metadata=meta,
                       **_primitives(solids))


def chassis_transform(ns: int, chassis: dict, at=(0.0, 0.0, 0.0)) -> FrameTransforms:
    """`world` -> `chassis`: a `/chassis` estimate's roll, pitch and yaw as a frame at `at`."""
    r, p, y = (0.5 * float(chassis[k]) for k in ("roll", "pitch", "yaw"))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    q = Quaternion(w=cr * cp * cy + sr * sp * sy, x=sr * cp * cy - cr * sp * sy,
                   y=cr * sp * cy + sr * cp * sy, z=cr * cp * sy - sr * sp * cy)
    x, yy, z = (tuple(float(c) for c in at) + (0.0, 0.0, 0.0))[:3]
    return FrameTransforms(transforms=[FrameTransform(
        timestamp=stamp_of(ns), parent_frame_id=FRAME, child_frame_id="chassis",
        translation=Vector3(x=x, y=yy, z=z), rotation=q)])


def stamp_of(ns: int) -> Timestamp:
    return Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


class SceneMessages:
    """Turns `/world` samples into `/scene`, `/tf` and `/com` messages for one run."""

    def __init__(self, scenery: dict, peak_torque: float):
        self.fixed = scenery["fixed"]
        self.moving = scenery["moving"]
        self.n = int(scenery.get("modules", 0))
        self.peak = float(peak_torque)
        self._of_module = [[j for j, s in enumerate(self.moving) if s["module"] == i]
                           for i in range(self.n)]
        self._trunk = [j for j, s in enumerate(self.moving) if s["module"] < 0 and s["robot"]]
        self._platform = [j for j, s in enumerate(self.moving) if not s["robot"]]
        # what every frame repeats, made once: the moving solids' kinds and sizes (each
        # message copies what it is given), the colours that do not change, and the
        # fixed solids whole (only the entity's stamp changes)
        self._sizes = [(s["kind"], _size(s["size"])) for s in self.moving]
        self._trunk_colour = _colour(TRUNK_COLOUR)
        self._fixed_colour = {kind: _colour(c) for kind, c in FIXED_COLOUR.items()}
        self._world = _primitives((s["kind"], s["pose"], _size(s["size"]),
                                   self._fixed_colour[s["kind"]]) for s in self.fixed)
        self._path: list[tuple[float, float, float]] = []
        self._repeated_at: float | None = None

    def frame(self, t: float, ns: int, poses, com, torque=None, deflection=None
              ) -> tuple[SceneUpdate, FrameTransforms, PoseInFrame]:
        """The messages of one `/world` sample at run time t (s), log time ns; `torque` and
        `deflection` (per module, N m and rad) from the latest `/joints`, if any."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 7)
        if len(poses) != len(self.moving):
            raise ValueError(f"{len(poses)} poses for {len(self.moving)} moving solids")
        poses = poses.tolist()  # Python floats: the messages' fields take them fastest
        stamp = stamp_of(ns)
        com3 = tuple(float(c) for c in com) + (0.0,) * (3 - len(com))
        self._path.append(com3)
        sizes, entities = self._sizes, []
        for i, solids in enumerate(self._of_module):
            tq = float(torque[i]) if torque is not None and i < len(torque) else 0.0
            colour = _colour(torque_colour(tq, self.peak))
            meta = {"torque_Nm": round(tq, 4)}
            if deflection is not None and i < len(deflection):
                meta["deflection_rad"] = round(float(deflection[i]), 5)
            entities.append(_entity(f"module {i + 1}", stamp, [
                (sizes[j][0], poses[j], sizes[j][1], colour) for j in solids], meta))
        if self._trunk:
            entities.append(_entity("trunk", stamp, [
                (sizes[j][0], poses[j], sizes[j][1], self._trunk_colour) for j in self._trunk]))
        if self._platform:
            entities.append(_entity("platform", stamp, [
                (sizes[j][0], poses[j], sizes[j][1], self._fixed_colour[sizes[j][0]])
                for j in self._platform]))
        if self._repeated_at is None or t - self._repeated_at >= REPEAT - 1e-9:
            self._repeated_at = t
            entities.append(SceneEntity(timestamp=stamp, frame_id=FRAME, id="world",
                                        metadata=[], **self._world))
            entities.append(SceneEntity(timestamp=stamp, frame_id=FRAME, id="com path", lines=[
                LinePrimitive(thickness=0.01, points=[Point3(x=x, y=y, z=z)
                                                     for x, y, z in self._path],
                              color=_colour(PATH_COLOUR))]))
        transforms = [self._transform(stamp, "body", poses[self._body()])]
        transforms += [self._transform(stamp, f"module {i + 1}", poses[s[0]])
                       for i, s in enumerate(self._of_module) if s]
        com_pose = PoseInFrame(timestamp=stamp, frame_id=FRAME, pose=_pose(com3 + (1, 0, 0, 0)))
        return SceneUpdate(entities=entities), FrameTransforms(transforms=transforms), com_pose

    def _body(self) -> int:
        if self._trunk:
            return self._trunk[0]
        return self._of_module[0][0] if self.n and self._of_module[0] else 0

    @staticmethod
    def _transform(stamp: Timestamp, child: str, p) -> FrameTransform:
        return FrameTransform(timestamp=stamp, parent_frame_id=FRAME, child_frame_id=child,
                              translation=Vector3(x=p[0], y=p[1], z=p[2]),
                              rotation=Quaternion(x=p[4], y=p[5], z=p[6], w=p[3]))
