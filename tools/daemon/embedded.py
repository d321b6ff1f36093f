"""The embedded simulator of `sea control --sim WORLD`: the robot's simulated modules on an
in-process bus (`sim.bus.inprocess`), answering in the loop's own thread, one control period of
physics per SYNC (paced by the loop's deadlines when --realtime)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.interface import Controller
from sim import worlds
from sim.world.ground_truth import GroundTruth
from sim.bus.inprocess import pair
from sim.world.robots import ROBOTS
from sim.bus.server import SimulatedModules


def standing_pose(robot: str, controller: Controller) -> np.ndarray | None:
    """Where a robot is placed at the start: the hexapod standing in the controller's nominal
    stance (bent into it on the floor, the legs would fight through the feet's friction); the
    snake straight (None)."""
    return controller.reset(0.0) if robot == "hexapod12" else None


@dataclass
class Embedded:
    """The embedded simulator a session runs on: the world spec (sim.worlds), and what the run
    puts in it. `running` is an embedded simulator that outlives the session instead, as
    (host end, SimulatedModules) from sim.bus.inprocess.pair: a host restart against the same
    modules (bench/soak.py, the e-stop tests)."""

    world: str
    pushes: list = field(default_factory=list)  # sim.physics.planar.Push, on a planar world
    options: dict = field(default_factory=dict)  # to the world's backend: ground_friction,
    #   initial_joints, ...
    faults: list = field(default_factory=list)  # sim.module.faults.Fault, in the modules
    fault_seed: int = 0
    running: tuple | None = None
    overlap: bool = True  # a SYNC's physics runs while the loop goes on (sim.bus.overlap): the
    #   same numbers, on a second core; the faster path of the daemon's run in every world
    #   family (docs/simulator.md, "Speed": bench/overlap_pairs.py)
    v1_nodes: tuple = ()  # modules of protocol v1.0 (no IMU, no v1.1 registers)
    imu_less: tuple = ()  # v1.1 modules without an IMU fitted
    imu_seed: int = 0  # the IMUs' noise (sim.module.imu)


def embedded_modules(sim: Embedded, robot: str, controller: Controller, *, rate: float):
    """(the host's bus, the SimulatedModules, the world's ground truth or None for `ideal`)."""
    if sim.running is not None:
        bus, modules = sim.running
        return bus, modules, _ground_truth(modules)
    spec = ROBOTS[robot]
    kind = worlds.kind(sim.world)
    if sim.pushes and not kind.pushes:
        raise ValueError(f"pushes need a planar world, not {sim.world!r}")
    options = dict(sim.options)
    pose = standing_pose(robot, controller)
    if pose is not None and kind.engine == "mujoco":
        options.setdefault("initial_joints", pose)
    backend = worlds.build(sim.world, spec, **options)
    for push in sim.pushes:
        backend.add_push(push)
    bus, modules = pair(lambda end: SimulatedModules(end, spec, backend=backend, rate=rate,
                                                     mode="lockstep", faults=list(sim.faults),
                                                     fault_seed=sim.fault_seed, overlap=sim.overlap,
                                                     v1_nodes=sim.v1_nodes, imu_less=sim.imu_less,
                                                     imu_seed=sim.imu_seed))
    return bus, modules, _ground_truth(modules)


def _ground_truth(modules: SimulatedModules):
    """The modules' backend as the host may read it (sim.bus.overlap), if it has a world."""
    backend = modules.backend
    inner = getattr(backend, "inner", backend)
    return backend if isinstance(inner, GroundTruth) else None
