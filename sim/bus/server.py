"""`SimulatedModules`: a robot's worth of simulated SEA modules served on a python-can bus.

Two clocks (docs/simulator.md, "Modes"):
- lockstep: physics advances exactly one control period (1 / rate) after each SYNC, so a run is
  deterministic and as fast as the CPU allows; the module clock is simulated time.
- realtime: physics follows the wall clock in physics_dt steps; the module clock is wall time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import threading
import time

import can

from ..physics.backend import PhysicsBackend
from .overlap import Overlapped
from ..module.firmware import ModuleFirmware
from ..module.faults import Fault, FaultInjector
from ..module.imu import ImuErrors
from ..world.robots import RobotSpec, robot
from ..physics.backend import ideal_backend

MODES = ("lockstep", "realtime")


class SimulatedModules:
    def __init__(self, bus: can.BusABC, robot_spec: RobotSpec | str = "snake18", *,
                 backend: PhysicsBackend | None = None, mode: str = "lockstep",
                 rate: float = 100.0, physics_dt: float = 0.001, first_node: int = 1,
                 faults: Sequence[Fault] = (), fault_seed: int = 0, overlap: bool = False,
                 v1_nodes: Sequence[int] = (), imu_less: Sequence[int] = (),
                 imu_errors: ImuErrors | None = None, imu_seed: int = 0) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if not rate > 0:
            raise ValueError(f"rate must be positive, got {rate!r}")
        self.spec = robot(robot_spec) if isinstance(robot_spec, str) else robot_spec
        if isinstance(bus, str):
            raise TypeError("SimulatedModules takes an open bus (sea_modules.bus.open_bus), not a "
                            f"spec: {bus!r}")
        self.bus = bus  # the caller's: it opens and shuts it
        self.backend = backend if backend is not None else ideal_backend(self.spec, physics_dt)
        self.overlap = overlap
        if overlap:  # a SYNC's period steps while the sender goes on (deliver, sim.bus.overlap)
            self.backend = Overlapped(self.backend)
        self.mode, self.rate, self.period = mode, rate, 1.0 / rate
        self.physics_dt = physics_dt
        nodes = range(first_node, first_node + self.spec.n_modules)
        for fault in faults:
            stray = sorted(set(fault.nodes or ()) - set(nodes))
            if stray:
                raise ValueError(f"fault {fault.kind} names node(s) {stray}: the modules are "
                                 f"nodes {nodes.start}..{nodes.stop - 1}")
        # faults (sim.module.faults) sit between the firmware and the bus
        self.faults = FaultInjector(faults, self._send, seed=fault_seed) if faults else None
        self.firmware = ModuleFirmware(nodes, self.backend,
                                       self.faults.send if self.faults else self._send,
                                       faults=self.faults, lockstep=mode == "lockstep",
                                       send_all=None if self.faults or not hasattr(
                                           bus, "send_all") else self._send_all,
                                       v1_nodes=v1_nodes, imu_less=imu_less,
                                       imu_errors=imu_errors, imu_seed=imu_seed)
        self.frames_sent = 0
        self.send_errors = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = 0.0
        self.error: BaseException | None = None

    @property
    def thread(self) -> threading.Thread | None:
        """The serving thread after `start()` (for profiling: bench/bus_cycle.py)."""
        return self._thread

    @property
    def nodes(self) -> range:
        return range(int(self.firmware.nodes[0]), int(self.firmware.nodes[-1]) + 1)

    def _send(self, arbitration_id: int, data: bytes) -> None:
        try:
            self.bus.send(can.Message(arbitration_id=arbitration_id, data=data,
                                      is_extended_id=False))
            self.frames_sent += 1
        except can.CanError:
            self.send_errors += 1  # a real module's frame would be lost too

    def _send_all(self, frames: list[tuple[int, bytes]]) -> None:
        """Frames in order, in one call, on a bus that takes a batch (`send_all`: the
        in-process bus's modules' end, cannelloni's stream); on any other the firmware sends
        them one by one. A batch that fails is lost whole, counted as `_send` counts one."""
        try:
            self.bus.send_all([can.Message(arbitration_id=a, data=d, is_extended_id=False)
                               for a, d in frames])
            self.frames_sent += len(frames)
        except can.CanError:
            self.send_errors += len(frames)

    def module_time(self) -> float:
        if self.mode == "lockstep":
            return self.backend.time
        return time.perf_counter() - self._t0

    # ------------------------------------------------------------------ running
    def run(self, stop: threading.Event | None = None,
            on_booted: Callable[[], None] | None = None,
            on_step: Callable[[], None] | None = None) -> None:
        """Serve until `stop` (or `self.stop()`) is set; `on_booted()` once the modules have
        sent their boot-up frames; `on_step()` after each step of the physics, in this thread
        (where the world may be read: a viewer's feed)."""
        stop = stop or self._stop
        fw = self.firmware
        self._t0 = time.perf_counter()
        fw.boot(self.module_time(), self._t0)
        if on_booted is not None:
            on_booted()
        realtime = self.mode == "realtime"
        while not stop.is_set() and not self._stop.is_set():
            wall = time.perf_counter()
            if realtime:
                behind = (wall - self._t0) - self.backend.time
                if behind >= self.physics_dt:
                    self.backend.step(self.physics_dt * int(behind / self.physics_dt))
                    if on_step is not None:
                        on_step()
            horizon = min(fw.next_duty(), wall + 0.05)
            if realtime:
                horizon = min(horizon, self._t0 + self.backend.time + self.physics_dt)
                if self.faults is not None:  # delayed frames and late SYNCs on time
                    horizon = min(horizon, self._t0 + self.faults.next_due())
            try:
                msg = self.bus.recv(timeout=max(0.0, horizon - time.perf_counter()))
            except (OSError, can.CanError):
                if stop.is_set() or self._stop.is_set():
                    return  # the bus was shut after a stop was asked for: nothing to serve
                raise
            wall = time.perf_counter()
            if msg is not None and not msg.is_error_frame and not msg.is_remote_frame:
                synced = self._handle(msg, self.module_time(), wall)
                if synced and not realtime:
                    self.backend.step(self.period)
                    if on_step is not None:
                        on_step()
            fw.tick(self.module_time(), wall, supervise=realtime)
            self._fault_tick(wall)

    # ------------------------------------------------------------------ in process
    def boot_in_process(self) -> None:
        """Boot for `sim.bus.inprocess`: no thread; frames arrive through `deliver`."""
        self._t0 = time.perf_counter()
        self.firmware.boot(self.module_time(), self._t0)

    def deliver(self, msg: can.Message) -> None:
        """Act on one frame now, in the caller's thread (an in-process bus): a SYNC steps the
        physics by one control period, whatever the mode, since the sender paces the run. With
        `overlap`, that period runs on while the sender goes on (sim.bus.overlap)."""
        if msg.is_error_frame or msg.is_remote_frame:
            return
        wall = time.perf_counter()
        if self._handle(msg, self.backend.time, wall):
            if self.overlap:
                self.backend.begin_step(self.period)
            else:
                self.backend.step(self.period)
        self.firmware.tick(self.backend.time, wall)
        self._fault_tick(wall)

    def _handle(self, msg: can.Message, now: float, wall: float) -> bool:
        """One received frame to the firmware, heard by the modules the faults let hear it."""
        data = bytes(msg.data)
        hear = None if self.faults is None else self.faults.hearing(msg.arbitration_id, data)
        return self.firmware.handle(msg.arbitration_id, data, now, wall,
                                    extended=msg.is_extended_id or msg.is_fd, hear=hear)

    def idle(self) -> None:
        """Let the modules' clocks run while no frame arrives (in-process bus)."""
        wall = time.perf_counter()
        self.firmware.tick(self.backend.time, wall)
        self._fault_tick(wall)

    def _fault_tick(self, wall: float) -> None:
        if self.faults is not None:
            fw, now = self.firmware, self.module_time()
            self.faults.tick(now, reboot=lambda mask: fw._reboot(mask, now, wall),
                             bus_off=lambda mask, off, secs: fw.bus_off(mask, off, secs, now, wall),
                             late_sync=lambda mask, data: fw.sync(mask, data, now, wall))

    def _run_guarded(self) -> None:
        try:
            self.run()
        except BaseException as exc:  # surfaced by stop() and by tests
            self.error = exc
            raise

    def start(self) -> "SimulatedModules":
        """Serve in a background thread. RuntimeError if it serves already (`with` starts
        it: `with SimulatedModules(...)`, not `with SimulatedModules(...).start()`), as two
        threads would both read the bus."""
        if self._thread is not None and self._thread.is_alive():
            raise RuntimeError("the simulated modules are served already")
        self._thread = threading.Thread(target=self._run_guarded, daemon=True,
                                        name=f"SimulatedModules[{self.spec.name}]")
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self.error is not None:
            raise RuntimeError(f"simulated modules failed: {self.error!r}") from self.error

    def __enter__(self) -> "SimulatedModules":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
