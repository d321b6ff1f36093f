"""One run of the daemon (`sea control`, and every experiment): discover the modules, configure
and enable them, run `ControlLoop`, stop, and finish the log. `Session` holds a run's options,
`Hooks` what an experiment adds to them; `run_session` runs it and returns the summary."""

from __future__ import annotations

import json
import shlex
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from controller.interface import Controller
from controller.steering import SteeredController
from sea_modules import ModuleGroup
from sea_modules.bus import open_bus
from sea_modules.driver import ConfigError, DiscoveryError, DriverError, StateError
from sea_modules.protocol import ConfigStatus, State
from sim.world.progress import wave_period

from ..logs.live_view import live_banner
from ..logs.run_log import McapLog
from .. import version
from .capture import Capture
from .commands import CommandServer
from .embedded import Embedded, embedded_modules
from .watch import Ending, sink as _sink
from .imu import configure_imu
from .config import Limits, LoopConfig, LoopResult, default_lost_after
from .loop import ControlLoop
from .notify import Notifier
from .progress import Ticker
from .viewer_steering import SteerFromViewer


def default_watchdog_ms(rate: float) -> float:
    """The modules' watchdog unless asked otherwise: 50 ms or 5 control periods, the longer."""
    return max(50.0, 5000.0 / rate)


@dataclass
class Session:
    """One run of the daemon, as `sea control` makes it from its options. `sim` is the embedded
    simulator: a world spec, or an `Embedded` with pushes, faults or backend options; None
    runs on `bus`."""

    controller: Controller
    robot: str = "snake18"
    sim: Embedded | str | None = None
    bus: str | None = None
    rate: float = 100.0
    duration: float = 10.0
    ramp: float = 2.0
    realtime: bool = False  # run on the wall clock (the embedded simulator too)
    lockstep: bool = False  # with bus: the far side is a lockstep simulator, whatever it says
    lost_after: int | None = None  # None: tools.daemon.loop.default_lost_after
    max_overrun_fraction: float = 0.05  # beyond it, skipped periods or missing feedback fail
    registers: dict = field(default_factory=dict)  # written before enabling (watchdog included)
    log: str | None = None
    can_log: bool = True
    live: tuple[str, int] | None = None  # serve the log's channels live (host, port)
    can_frames: bool = False  # each raw frame also on /can/frame, decoded
    command_socket: str | None = None  # steering commands on this Unix socket
    command_sync: float | None = None  # s: the run waits for a planner's step at each tick
    steering: dict | None = None  # the steering limits (controller.steering.Limit by name)
    imu_divider: int = 1  # IMU frames every N SYNCs from the modules that have one (0: off)
    still: float = 1.0  # s still before enabling, for the estimator's gyro calibration
    chain: str | None = None  # the estimator's kinematic chain (None: the robot's, by world)

    def __post_init__(self) -> None:
        if isinstance(self.sim, str):
            self.sim = Embedded(self.sim)

    @property
    def mode(self) -> str | None:
        """lockstep or realtime; None on a bus without either flag: then the modules' `clock`
        register decides (a lockstep simulator says so, hardware runs on its own clock)."""
        if self.realtime:
            return "realtime"
        return "lockstep" if self.sim or self.lockstep else None


@dataclass
class Hooks:
    """What an experiment adds to a session: an end condition, checked every 0.1 s of the run
    on the simulated world (`until(backend)` returns the reason to stop, or None), and extra
    MCAP metadata records."""

    until: Callable | None = None
    metadata: dict = field(default_factory=dict)


def run_session(s: Session, stop: threading.Event | None = None,
                hooks: Hooks | None = None) -> dict:
    """Discover, configure, enable, run the loop, stop, finish the log: the daemon's run.
    Returns the summary; its "exit" is the command's exit code (0 done, 1 failed, 3 modules
    missing at discovery). A bus that cannot be opened raises BusUnavailable."""
    stop = stop or threading.Event()
    hooks = hooks or Hooks()
    if not s.registers:
        s.registers = {"watchdog_ms": default_watchdog_ms(s.rate)}
    bus, sim, backend = _modules(s)
    if s.mode != "lockstep":
        # A thread waiting for the GIL asks its holder to drop it after the switch interval,
        # 5 ms by default: a whole period at 200 Hz. The loop shares the process with the
        # driver's receiver, so ask sooner.
        sys.setswitchinterval(0.0005)
    end = Ending(backend, hooks.until, stop)
    log = capture = commands = None
    try:  # the bus is open first: one that will not open leaves no log behind
        commands = _open_commands(s, backend)
        log = _open_log(s, backend, hooks)
        if log and s.can_log:
            capture = Capture(log, bus, sim, s.bus)
            if s.imu_divider:  # setup comes before the still phase, before the run's t = 0
                capture.before = -s.still
        return _run(s, bus, sim, backend, log, capture, end, stop, commands)
    finally:
        if commands is not None:
            commands.close()
        outlives = s.sim is not None and s.sim.running is not None
        if not outlives:
            bus.shutdown()
        elif capture is not None:
            capture.detach()
        if log is not None:
            log.close()


def _open_commands(s: Session, backend) -> CommandServer | None:
    """The command channel, steering the session's controller (which it wraps), if asked;
    with `command_sync`, a planner steps the run, and sees the simulated robot's pose."""
    if not s.command_socket:
        if s.command_sync is not None:
            raise ValueError("--command-sync needs --command-socket")
        return None
    steered = (s.controller if isinstance(s.controller, SteeredController)
               else SteeredController(s.controller, s.steering))
    pose = None if backend is None else (lambda: {
        "com": backend.centre_of_mass().tolist(),
        "modules": backend.module_positions().tolist()})
    server = CommandServer(s.command_socket, steered, sync=s.command_sync, pose=pose)
    s.controller = steered
    return server


def _open_log(s: Session, backend, hooks: Hooks) -> McapLog | None:
    """The run's log (a file, a live view, or both), with the world's solids if it has one."""
    if not (s.log or s.live):
        return None
    log = McapLog(s.log, metadata=_metadata(s, backend, hooks.metadata), live=s.live,
                  can_frames=s.can_frames and s.can_log,
                  publish_listener=SteerFromViewer(s.command_socket) if s.command_socket else None,
                  background=s.mode == "lockstep")
    if log.live_port is not None:
        print(f"sea: {live_banner(s.live[0], log.live_port)}", file=sys.stderr, flush=True)
    scenery = getattr(backend, "scenery", None)
    if scenery is not None:
        log.add_scenery(scenery().as_dict(), backend.spec.peak_torque)
    return log


def _modules(s: Session):
    """(the open bus, simulated modules or None, ground truth or None) for the run."""
    if s.sim is not None:
        return embedded_modules(s.sim, s.robot, s.controller, rate=s.rate)
    return open_bus(s.bus), None, None


def _run(s, bus, sim, backend, log, capture, end, stop, commands=None) -> dict:
    """The run on open modules: setup, the loop, the summary."""
    notify = Notifier()
    # the loop gives every cycle its mode's feedback deadline (LoopConfig)
    group = ModuleGroup(bus, range(1, s.controller.n_joints + 1))
    try:
        try:
            limits = _setup(group, s.registers)
            mode = s.mode or announced_clock(group)
            estimator, imu = configure_imu(group, s.imu_divider, s.robot, _engine(s),
                                           s.chain)
        except DriverError as exc:  # missing modules (the environment: exit 3), modules not
            #   DISABLED (an e-stop latched, a fault) or a register a module refused (exit 1)
            return _setup_failed(s, log, group, exc)
        lost_after = s.lost_after or default_lost_after(
            s.rate, float(s.registers.get("watchdog_ms", default_watchdog_ms(s.rate))))
        if log:
            log.add_metadata("clock", {"mode": mode, "from": "options" if s.mode else
                                       "the modules' clock register"})
        config = LoopConfig(rate=s.rate, mode=mode, duration=s.duration, ramp=s.ramp,
                            lost_after=lost_after, limits=limits,
                            max_overrun_fraction=s.max_overrun_fraction, still=s.still)
        ticker = Ticker(s.rate)
        loop = ControlLoop(group, s.controller, config,
                           sink=_sink(log, backend, s.rate, end, ticker, commands),
                           on_ready=notify.ready, on_alive=notify.alive, estimator=estimator)
        if capture is not None:
            capture.loop = loop
        t_wall = time.perf_counter()
        if log:
            _log_start(log, imu, s.still if estimator is not None else 0.0)
        try:
            result = loop.run(stop)
        finally:
            end.still = loop.still_time
            ticker.finish()
            if commands is not None:
                commands.finish()
        wall = time.perf_counter() - t_wall
        counters = group.counters()
    finally:
        notify.stopping()
        if capture is not None:
            capture.stop()
        group.close()
    summary = _summary(s, s.controller, result, wall, backend, end)
    summary.update(exit=0 if result.ok else 1, lost_after=lost_after, mode=mode,
                   driver=_driver_counts(counters), imu=imu.as_dict())
    if sim is not None and sim.faults is not None:
        summary["faults"] = {k: v for k, v in sim.faults.counts.items() if v}
        summary["frames_lost"] = dict(sim.faults.dropped)
    return summary


def _setup_failed(s: Session, log, group, exc: DriverError) -> dict:
    """The summary of a run whose setup failed, and its event in the log."""
    if log:
        log.start_clock()
        log.write("/events", 0.0, {"level": "error", "kind": "setup", "text": str(exc)})
    missing = isinstance(exc, DiscoveryError)
    hint = (f"; are they powered, on this bus, at these node ids? `sea bus scan --bus "
            f"{s.bus}` lists what answers" if missing and s.bus else "")
    return {"exit": 3 if missing else 1, "ok": False, "reason": f"setup: {exc}{hint}",
            "log": s.log, "driver": _driver_counts(group.counters())}


def _log_start(log: McapLog, imu, still: float) -> None:
    """The log's clock and its first event: the run's t = 0 is the first control cycle's
    wall time, `still` seconds from now (the still phase runs before it, at negative times);
    the IMUs' setup."""
    log.start_clock(time.time_ns() + int(round(still * 1e9)))
    log.write("/events", -still, {"level": "warning" if imu.lacking else "info", "kind": "imu",
                                  "text": imu.text(), **imu.as_dict()})


def _engine(s: Session) -> str | None:
    """The engine of the session's embedded world (None on a bus: hardware, or a simulator
    elsewhere)."""
    if s.sim is None:
        return None
    from sim import worlds
    return worlds.kind(s.sim.world).engine


def _setup(group: ModuleGroup, registers: dict) -> Limits:
    """Discovery (every module), the end of their boot, the DISABLED check, configuration;
    the limits read back."""
    group.discover(strict=True)
    group.wait_booted()  # discovery returns on the boot-up frame, which says BOOT
    _check_ready(group)
    group.configure(registers)
    return Limits.read(group)


def announced_clock(group: ModuleGroup) -> str:
    """"lockstep" when every module's `clock` register says it is a lockstep simulator,
    "realtime" when every one runs on its own clock (hardware, or firmware older than the
    register, which refuses it as unknown)."""
    try:
        clocks = set(group.read_all("clock").values())
    except ConfigError as exc:
        if exc.status == ConfigStatus.UNKNOWN_REGISTER:
            return "realtime"
        raise
    if len(clocks) > 1:
        raise DriverError("the modules disagree on their clock register (some lockstep "
                          "simulators, some not): give --lockstep or --realtime")
    return "lockstep" if clocks == {1.0} else "realtime"


def _driver_counts(counters) -> dict:
    """The driver's counters for the summary (sea_modules.records.Counters)."""
    return {k: v for k, v in counters.as_dict().items() if k not in ("n", "consecutive_missing")}


def _check_ready(group: ModuleGroup) -> None:
    """Every module must be DISABLED before the daemon touches it. An e-stop stays latched
    across a host restart, and a module left in a fault or SAFE is not cleared behind the
    operator's back: `sea bus clear` is the explicit action that releases them."""
    states = group.states
    others = {n: st for n, st in states.items() if st != State.DISABLED}
    if others:
        err = StateError(State.DISABLED, others)
        hint = ("; an e-stop is latched: release it with `sea bus clear` when it is safe"
                if State.ESTOP in others.values() else
                "; clear faults with `sea bus clear [--node N]`")
        raise DriverError(f"{err}{hint}") from err


def _metadata(s: Session, backend, extra: dict) -> dict:
    controller = s.controller
    meta = {"run": {"command": shlex.join(sys.argv), "robot": s.robot,
                    "controller": controller.name,
                    "bus": s.bus or f"sim:{s.sim.world}",
                    "mode": s.mode or "as the modules' clock register says",
                    "rate": s.rate, "version": version(),
                    "parameters": " ".join(controller.names), "ramp": s.ramp,
                    "omega": controller.omega,
                    "registers": json.dumps(s.registers)},
            "controller": _constants(controller)}
    if s.sim is not None and s.sim.pushes:
        meta["pushes"] = {"pushes": json.dumps([vars(p) for p in s.sim.pushes])}
    meta.update(extra)
    world = backend.metadata() if backend is not None else {}
    if world:
        meta["world"] = {"spec": s.sim.world, **world}
    return meta


def _constants(controller: Controller) -> dict:
    out = {"name": controller.name}
    dyn = controller.dynamics
    for attr in ("mass", "damping", "stiffness"):
        if dyn is not None and hasattr(dyn, attr):
            out[attr] = json.dumps(np.asarray(getattr(dyn, attr)).tolist())
    return out


def _summary(s: Session, controller, result: LoopResult, wall: float, backend,
             end: Ending) -> dict:
    out = {"ok": result.ok, "reason": end.reason or result.reason, "controller": controller.name,
           "robot": s.robot, "simulated_or_run_time_s": round(result.sim_time, 4),
           "control_time_s": round(end.time, 4), "ramp_s": s.ramp, "wall_s": round(wall, 3),
           "loop": result.stats.summary(), "log": s.log}
    if backend is not None:
        moved = _movement(backend, controller, s.ramp + end.still, end.path_len)
        if "measured_from_s" in moved:  # on the run's clock, whose t = 0 came after the still
            moved["measured_from_s"] = round(moved["measured_from_s"] - end.still, 9)
        out.update(moved)
    return out


def _movement(backend, controller, ramp: float, samples: int | None = None) -> dict:
    """Section VI's figures for the ground truth's first `samples` centre-of-mass samples
    (sim.world.progress: the path sampled once per nominal wave period from the end of the
    ramp-in),
    or only the net displacement for a static shape."""
    period = wave_period(controller.omega)
    if period is None:
        path = backend.path[:samples]
        return {"displacement_m": np.round(np.subtract(path[-1], path[0]), 4).tolist()}
    return backend.progress(period, ramp, samples).as_dict()
