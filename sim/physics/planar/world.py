"""The 18-module snake on a board with pegs, in pymunk, seen from above.

Geometry (docs/simulator.md, "The planar snake"): modules of L = 0.0639 m, 0.205 kg, 5.08 cm diameter, in a chain.
Module i's actuator sits at its tail end. The odd modules 1, 3, ..., 17 (indices 0, 2, ...)
bend in the plane (yaw), and the even ones bend out of it (pitch), so in the plane those are
rigid. The plane therefore sees 10 rigid links: the head module, eight pairs (2, 3), (4, 5),
..., (16, 17), and the tail module 18. They are joined by the 9 yaw joints, 2 L apart. Each link
is a capsule of the module diameter.

Each yaw joint is a pin between its links plus a series-elastic actuator: a torsion spring of
stiffness k (and a little damping) from the motor angle to the joint angle, a pymunk
DampedRotarySpring whose rest angle is the motor angle. The joint angle is the tail-side link's
angle less the head-side one's (counter-clockwise positive).

Ground friction is isotropic Coulomb friction, the paper's braided polyester sleeve on the
board. Each module carries its weight at its centre on a friction point: a pivot to the ground
with no position correction and a force capped at mu m g. The solver keeps the point stuck
while the cap is not reached and lets it slide at the cap otherwise: stick and slip, with no
regularising velocity. The head and tail links have one point each, at their centre of
gravity, and also get a rotational cap mu m g L / 4, the friction torque of a spinning rod.

Each module of a pair stands on a foot of its own: a small body at the module's centre, pinned
to the link, carrying half the module's mass (the link keeps the rest, so the mass and the
centre of mass are the module's). The friction pivot holds the foot. Chipmunk clamps a pivot's
impulse along K^-1 v, K the effective mass at the anchor; on a point off a body's centre of
gravity K is anisotropic, and the friction then leans towards the link's axis: the floor
resists sliding along a link more than across it, and the snake drifted tail first 1.5 times
as fast as isotropic friction allows (docs/simulator.md, "The floor's drift"). A foot's anchor
is its own centre of gravity, so the friction opposes the slip, as the sleeve's does.

`ground_drag` adds isotropic viscous drag c v at each module centre (with
`ground_friction=0`, a viscous floor): the exact check that the centre of mass cannot
translate. Coefficients (our estimates, the paper gives none): mu = 0.25 on the ground, 0.1
between the sleeve and a peg.
"""

from __future__ import annotations

import math

from dataclasses import dataclass, field

import numpy as np
import pymunk
from pymunk import _chipmunk
from pymunk import batch as pb

from ...world.robots import SNAKE18, RobotSpec
from .contacts import PegContacts
from ...world import pegs as boards
from ...world.pegs import LANE_CLEARANCE, PEG_FRICTION, TAIL_X, PegArray, for_snake, front_half_outside
from .push import Push
from .substeps import BodyPoints

GROUND_FRICTION = 0.25
FOOT = 0.5  # share of a pair module's mass on its foot (the friction point)
SPRING_DAMPING = 0.02  # N m s / rad, loss in the elastic element
GRAVITY = 9.81
SNAKE, PEG = 1, 2  # collision types
# The hot loop runs every physics substep. It reads Chipmunk in batch calls (pymunk's `batch`
# module: all bodies' angles and rates in one call, all contacts in another), sets the springs'
# rest angles with Chipmunk's own setter, and steps the space directly. Space.step's Python
# wrapper only matters when bodies are added or removed during a step or post-step callbacks
# are queued, and this world does neither. One checked step comes first: pymunk validates the bodies. Every call into Chipmunk
# releases the GIL, so fewer calls also means fewer hand-overs to the host's threads when the
# simulator shares a process with them (pinned: pymunk 7).
_SPACE_STEP = _chipmunk.lib.cpSpaceStep
_SET_REST = _chipmunk.lib.cpDampedRotarySpringSetRestAngle
_STATE = pb.BodyFields.ANGLE | pb.BodyFields.ANGULAR_VELOCITY
_MOTION = _STATE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY  # per body: angle, x, y,
#   vx, vy, angular velocity (pymunk's batch order)


@dataclass
class StepMeasurement:
    """Ground truth over the last physics step (one control period)."""

    contact_force: np.ndarray  # (10, 2) N, mean force from the pegs on each link
    external_torque: np.ndarray  # (9,) N m, pegs and pushes behind each joint, about it
    peg_contacts: int  # link-peg contacts summed over the substeps
    pushes: list = field(default_factory=list)


class PlanarWorld:
    """The snake and its pegs in a pymunk space. Lengths in metres, angles in radians."""

    def __init__(self, pegs: PegArray, spec: RobotSpec = SNAKE18, *,
                 spring_k: float | np.ndarray | None = None,
                 ground_friction: float | np.ndarray = GROUND_FRICTION, peg_friction: float = PEG_FRICTION,
                 spring_damping: float = SPRING_DAMPING, ground_drag: float = 0.0,
                 tail_x: float = TAIL_X,
                 clearance: float = LANE_CLEARANCE):
        if spec.n_modules % 2:
            raise ValueError("the planar snake needs an even number of modules")
        self.spec = spec
        L, m, r = spec.module_length, spec.module_mass, spec.module_diameter / 2
        n_mod = spec.n_modules
        self.n_joints = n_mod // 2
        self.n_links = self.n_joints + 1
        # module centres along -x from the head, the tail just inside the board's left edge
        head_x = boards.head_x(n_mod, L, tail_x)
        self.module_x0 = head_x - (np.arange(n_mod) + 0.5) * L
        groups = [[0]] + [[2 * j - 1, 2 * j] for j in range(1, self.n_joints)] + [[n_mod - 1]]
        self.link_modules = groups
        self.link_mass = np.array([m * len(g) for g in groups])
        self._mass_column, self._total_mass = self.link_mass[:, None], self.link_mass.sum()
        self.link_length = np.array([L * len(g) for g in groups])
        self.joint_offset = L * (2 * np.arange(self.n_joints) + 1)  # from the head, straight

        self.space = pymunk.Space()
        self.space.collision_slop = 0.0005
        self.space.iterations = 10
        self._add_links(peg_friction)
        self._add_floor(ground_friction, ground_drag)
        self._add_joints(spec.spring_k if spring_k is None else spring_k, spring_damping, head_x)

        self._cp_space, self._checked = self.space._space, False
        self._state = pb.Buffer()
        ids = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, ids)
        order = np.frombuffer(ids.int_buf(), dtype=np.uint64)  # the links, then the ground
        self._link_of = {int(i): n for n, i in enumerate(order[: self.n_links])}
        if [self._link_of.get(b.id) for b in self.bodies] != list(range(self.n_links)):
            raise RuntimeError("pymunk's body order is not the order the links were added in")
        self._contacts = PegContacts(self.space, self._link_of, self.n_links)
        L = spec.module_length
        self._link_points = BodyPoints(self.bodies)
        self._joint_points = BodyPoints(self.bodies[1:], self.link_length[1:] / 2)
        self._module_points = BodyPoints(
            [self.bodies[i] for i, g in enumerate(groups) for _ in g],
            [o for g in groups for o in ([0.0] if len(g) == 1 else [L / 2, -L / 2])])
        self.rest = np.zeros(self.n_joints)  # the motor angles the springs pull towards
        # (joint, link): the link is behind the joint, on the tail side
        self._behind = np.arange(self.n_links)[None, :] > np.arange(self.n_joints)[:, None]
        self._now: tuple[np.ndarray, np.ndarray] | None = None
        self.pegs = for_snake(pegs, n_mod, L, r, tail_x=tail_x, clearance=clearance)
        for c in self.pegs.centres:
            peg = pymunk.Circle(self.space.static_body, self.pegs.radius,
                                (float(c[0]), float(c[1])))
            peg.friction, peg.elasticity, peg.collision_type = 1.0, 0.0, PEG
            self.space.add(peg)
        self.pushes: list[Push] = []
        self.time = 0.0
        self._reset_accumulators()

    def _add_links(self, peg_friction: float) -> None:
        """The 10 links: capsules of the module diameter, along -x from the head."""
        m, r = self.spec.module_mass, self.spec.module_diameter / 2
        self.bodies: list[pymunk.Body] = []
        self.shapes: list[pymunk.Shape] = []
        flt = pymunk.ShapeFilter(group=1)  # the snake does not collide with itself
        for i, g in enumerate(self.link_modules):
            length, mass = self.link_length[i], self.link_mass[i]
            if len(g) > 1:
                mass -= len(g) * FOOT * m  # the feet carry the rest
            a, b = (length / 2, 0.0), (-length / 2, 0.0)
            body = pymunk.Body(mass, pymunk.moment_for_segment(mass, a, b, r))
            body.position = (float(np.mean(self.module_x0[g])), 0.0)
            shape = pymunk.Segment(body, a, b, r)
            shape.friction = peg_friction  # pegs have friction 1: pymunk multiplies the two
            shape.elasticity = 0.0
            shape.collision_type = SNAKE
            shape.filter = flt
            shape.link = i
            self.space.add(body, shape)
            self.bodies.append(body)
            self.shapes.append(shape)

    def _add_floor(self, ground_friction, ground_drag: float) -> None:
        """A friction point at every module's centre (on a foot for the pairs' modules), the
        spin friction of the single-module links, and the optional viscous drag."""
        L, m, r = self.spec.module_length, self.spec.module_mass, self.spec.module_diameter / 2
        ground = self.space.static_body
        mu = np.broadcast_to(np.asarray(ground_friction, float), (self.spec.n_modules,))
        if np.any(mu < 0) or not ground_drag >= 0:
            raise ValueError(f"ground friction and drag must be non-negative, got "
                             f"{mu.tolist()} and {ground_drag}")
        self.drag = float(ground_drag)
        self.feet: list[tuple[pymunk.Body, int, float]] = []  # (foot, link, offset along it)
        for i, g in enumerate(self.link_modules):
            body = self.bodies[i]
            for mod in g:
                point = (float(self.module_x0[mod]), 0.0)
                holder = body
                if len(g) > 1:  # a foot at the module's centre (see the module docstring)
                    holder = pymunk.Body(FOOT * m, pymunk.moment_for_circle(FOOT * m, 0, r))
                    holder.position = point
                    self.space.add(holder, pymunk.PivotJoint(body, holder, point))
                    self.feet.append((holder, i, point[0] - body.position.x))
                if mu[mod] > 0:
                    f = pymunk.PivotJoint(ground, holder, point)
                    f.max_bias, f.max_force = 0.0, float(mu[mod]) * m * GRAVITY
                    self.space.add(f)
            if len(g) == 1:
                spin = pymunk.GearJoint(ground, body, 0.0, 1.0)
                spin.max_bias = 0.0
                spin.max_force = float(mu[g[0]]) * m * GRAVITY * L / 4
                self.space.add(spin)

    def _add_joints(self, spring_k, spring_damping: float, head_x: float) -> None:
        """The 9 yaw joints: a pin and the elastic element, Chipmunk's spring (damping applied
        implicitly) whose rest angle is the motor angle, set every substep."""
        k = np.broadcast_to(np.asarray(spring_k, float), (self.n_joints,))
        self.stiffness = k.copy()
        self._springs = []
        for j in range(self.n_joints):
            parent, child = self.bodies[j], self.bodies[j + 1]
            pin = pymunk.PivotJoint(parent, child, (float(head_x - self.joint_offset[j]), 0.0))
            spring = pymunk.DampedRotarySpring(child, parent, 0.0, float(k[j]), spring_damping)
            self.space.add(pin, spring)
            self._springs.append(spring._constraint)

    # ------------------------------------------------------------------ state
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(link angles, link angular velocities), (10,) each, in one batch call."""
        if self._now is None:
            buf = self._state
            buf.clear()
            pb.get_space_bodies(self.space, _STATE, buf)
            arr = np.frombuffer(buf.float_buf(), dtype=np.float64)[: 2 * self.n_links].copy()
            self._now = (arr[0::2], arr[1::2])  # kept until the space next moves
        return self._now

    def link_motion(self) -> np.ndarray:
        """(10, 6): each link's angle, centre x, y, velocity x, y and angular velocity now, in
        one batch call."""
        buf = pb.Buffer()
        pb.get_space_bodies(self.space, _MOTION, buf)
        return np.frombuffer(buf.float_buf(), dtype=np.float64)[: 6 * self.n_links] \
            .reshape(self.n_links, 6).copy()

    def link_angles(self) -> np.ndarray:
        return self.state()[0].copy()

    def moved(self, angles: np.ndarray | None = None, rates: np.ndarray | None = None) -> None:
        """Forget the cached state (after anything outside `step` moves a body), or take the
        links' angles and angular velocities as read by whatever moved them (compiled
        substeps) for it."""
        self._now = None if angles is None else (angles, rates)

    def joint_angles(self) -> np.ndarray:
        a = self.state()[0]
        return a[1:] - a[:-1]

    def joint_rates(self) -> np.ndarray:
        w = self.state()[1]
        return w[1:] - w[:-1]

    def pose(self, joint_angles: np.ndarray) -> None:
        """Lay the snake down bent to `joint_angles` (one per in-plane joint), the head link
        where it lies now and pointing the same way; nothing moves. The springs rest there too.
        For a world with pegs, the caller makes sure the bent body clears them
        (`penetration()`)."""
        theta = np.asarray(joint_angles, dtype=float)
        if theta.shape != (self.n_joints,):
            raise ValueError(f"need {self.n_joints} joint angles, got shape {theta.shape}")
        head = self.bodies[0]
        angles = head.angle + np.concatenate([[0.0], np.cumsum(theta)])
        centre = np.array(head.position)
        for j, body in enumerate(self.bodies):
            if j:
                back = np.array([math.cos(angles[j - 1]), math.sin(angles[j - 1])])
                fwd = np.array([math.cos(angles[j]), math.sin(angles[j])])
                centre = centre - back * self.link_length[j - 1] / 2 - fwd * self.link_length[j] / 2
            body.position = (float(centre[0]), float(centre[1]))
            body.angle = float(angles[j])
            body.velocity, body.angular_velocity = (0.0, 0.0), 0.0
        for foot, link, offset in self.feet:
            foot.position = self.bodies[link].local_to_world((offset, 0.0))
            foot.velocity = (0.0, 0.0)
        self.set_motor_angles(theta)
        self.moved()

    def set_motor_angles(self, theta_m: np.ndarray) -> None:
        """Set the springs' motor-side angles (their rest angles) for the next substep."""
        self.rest = np.asarray(theta_m, dtype=float)
        for spring, a in zip(self._springs, self.rest.tolist()):
            _SET_REST(spring, a)

    def link_positions(self) -> np.ndarray:
        return self._link_points()

    def module_positions(self) -> np.ndarray:
        """(18, 2) centres of the modules, head first."""
        return self._module_points()

    def joint_positions(self) -> np.ndarray:
        """(9, 2) world positions of the yaw joints (the head end of each child link)."""
        return self._joint_points()

    def centre_of_mass(self) -> np.ndarray:
        return (self._mass_column * self.link_positions()).sum(0) / self._total_mass

    def spring_torque(self) -> np.ndarray:
        """k (motor - joint angle): the torque each elastic element carries."""
        return self.stiffness * (self.rest - self.joint_angles())

    def front_half_outside(self) -> bool:
        """True once every module of the front half has left the convex hull of the pegs (the
        paper's end of a trial). A board without pegs has no hull, so never."""
        return front_half_outside(self.pegs, self.module_positions())

    def penetration(self) -> float:
        """The deepest overlap of any link with any peg now, m (0 when none)."""
        if not len(self.pegs):
            return 0.0
        worst = 0.0
        r = self.spec.module_diameter / 2 + self.pegs.radius
        for body, length in zip(self.bodies, self.link_length):
            a = np.array(body.local_to_world((length / 2, 0.0)))
            b = np.array(body.local_to_world((-length / 2, 0.0)))
            ab = b - a
            t = np.clip(((self.pegs.centres - a) @ ab) / (ab @ ab), 0.0, 1.0)
            d = np.linalg.norm(self.pegs.centres - (a + t[:, None] * ab), axis=1)
            worst = max(worst, float(r - d.min()))
        return max(worst, 0.0)

    # ------------------------------------------------------------------ stepping
    def add_push(self, push: Push) -> None:
        if not 0 <= push.link < self.n_links:
            raise ValueError(f"link must be in 0..{self.n_links - 1}, not {push.link}")
        if not push.end > push.start:
            raise ValueError(f"a push must end after it starts ({push.start} .. {push.end})")
        self.pushes.append(push)

    def _reset_accumulators(self) -> None:
        self._push = np.zeros((self.n_links, 3))  # the pushes' impulses: x, y, moment
        self._elapsed = 0.0

    def step(self, h: float) -> None:
        for push in self.pushes:
            if push.start <= self.time < push.end:
                body = self.bodies[push.link]
                fx, fy = push.force
                if push.frame == "link":
                    c, s = math.cos(body.angle), math.sin(body.angle)
                    fx, fy = c * fx - s * fy, s * fx + c * fy
                body.apply_force_at_world_point((fx, fy), body.position)
                jx, jy = fx * h, fy * h
                px, py = body.position
                self._push[push.link] += (jx, jy, px * jy - py * jx)
        if self.drag:
            self._apply_drag()
        if self._checked:
            _SPACE_STEP(self._cp_space, h)
        else:
            self.space.step(h)
            self._checked = True
        self._now = None
        if len(self.pegs):
            self._contacts.collect()
        self.time += h
        self._elapsed += h

    def _apply_drag(self) -> None:
        """Viscous drag -c v at every module's centre, for this substep."""
        L = self.spec.module_length
        for body, g in zip(self.bodies, self.link_modules):
            for offset in ([0.0] if len(g) == 1 else [L / 2, -L / 2]):
                point = body.local_to_world((offset, 0.0))
                v = body.velocity_at_world_point(point)
                body.apply_force_at_world_point((-self.drag * v.x, -self.drag * v.y), point)

    def measure(self) -> StepMeasurement:
        """Ground truth since the last call: the mean peg force on each link, and the torque
        about each joint of the peg and push forces on the links behind it (tail side). Held
        still, with no ground friction behind the joint, the joint's spring balances exactly
        that torque: reported torque = -external torque. Ground friction is not in it: it is
        the load the paper's friction offset F_offset stands for."""
        return self.measurement(self.take_measure())

    def take_measure(self) -> tuple:
        """What `measure` computes from, taken now and the accumulators started afresh: cheap,
        where the computing is not (`measurement`, when someone reads it)."""
        impulse, contacts = self._contacts.take()
        dt = self._elapsed or 1.0
        pushes = [p for p in self.pushes if p.start <= self.time and p.end > self.time - dt]
        out = (impulse, contacts, dt, self._push if self.pushes else None,
               self.joint_positions(), pushes)
        self._reset_accumulators()
        return out

    def measurement(self, taken: tuple) -> StepMeasurement:
        """`measure`'s StepMeasurement from what `take_measure` took."""
        impulse, contacts, dt, push, r, active = taken
        contact = impulse / dt
        force = contact[:, :2]  # the pegs' alone
        total = contact + push / dt if push is not None else contact
        moment = total[:, 2]
        # moment about joint j of link l's forces: M_l - r_j x F_l; joint j's tail: l > j
        fx, fy = total[None, :, 0], total[None, :, 1]
        about = moment[None, :] - (r[:, 0:1] * fy - r[:, 1:2] * fx)
        tail = np.where(self._behind, about, 0.0).sum(axis=1)
        return StepMeasurement(force, tail, contacts, active)
