"""The control loop: feedback -> tau_ext -> controller step -> setpoints, at a fixed rate.

docs/daemon.md, `sea control`. Two clocks:
- lockstep: the simulated modules advance one control period per SYNC, so the loop neither
  sleeps nor holds a wall-clock deadline: it waits for every cycle's feedback, and a run is
  deterministic;
- realtime: each cycle starts at an absolute deadline t0 + k / rate (`time.perf_counter`). It
  sleeps to 200 us before the deadline and spins the rest. The feedback deadline is a fraction
  of the period. After an overrun the loop keeps its phase: it skips the periods it missed,
  counts them, and steps the controller over the skipped time, as ros2_control's controller
  manager does.

Around the loop:
- **Start.** The modules are enabled where they stand. The setpoints then blend from the
  measured pose into the controller's over `ramp` seconds.
- **Stop.** On a stop request or at the end of the run, the setpoints ramp to the straight
  pose, and the modules are disabled (limp).
- **Lost module.** A module whose feedback is missing for `lost_after` cycles in a row is lost.
  The loop then disables every module at once (a safe stop, no ramp) and reports failure
  (exit code 1 from the command line). It never carries on silently. A module that reports a
  fault, an e-stop or an expired watchdog in its status, or that is no longer enabled (one that
  rebooted comes back DISABLED), gets the same safe stop: the loop never re-enables a module.
- **Setpoint limits.** Before they go out, setpoints are clamped to each module's position
  limits and moved at most `speed_limit * dt` per cycle (`Limits`, read from the modules'
  registers): the modules clamp them again on their side. A controller output that is not
  finite is a safe stop, never a "keep" on the wire.
- **tau_ext** is the negated spring torque the modules report (see docs/controller.md). A
  module whose feedback is missing this cycle keeps its last torque. A torque beyond
  `implausible` x its `torque_limit` cannot come through a healthy spring (the motor would
  slip first): that feedback is counted and treated as missing.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import can
import numpy as np

from sea_modules.driver import DriverError
from sea_modules.protocol.constants import Status

from controller.estimation import ChassisEstimator
from controller.interface import Controller, check_controller

from ..logs.channels import joints_message
from .config import LoopConfig, LoopResult
from .pacing import sleep_until
from .sensing import Sensing
from .stats import LoopStats

TRIPPED = int(Status.FAULT | Status.ESTOP | Status.WATCHDOG)
ENABLED = int(Status.ENABLED)

Sink = Callable[[str, float, dict], None]  # (topic, time in s, message)
# the events that end a run, one of them last in every finished log (`sea log info`, the soak)
ENDINGS = ("stop", "tripped", "lost", "bus", "controller", "error")


class ControlLoop:
    """Runs `controller` on the modules of `group` (a `sea_modules.ModuleGroup`)."""

    def __init__(self, group, controller: Controller, config: LoopConfig, *,
                 sink: Sink | None = None, on_ready: Callable[[], None] | None = None,
                 on_alive: Callable[[], None] | None = None,
                 estimator: ChassisEstimator | None = None):
        config.check()
        check_controller(controller)
        if len(group.nodes) != controller.n_joints:
            raise ValueError(f"the controller drives {controller.n_joints} joints, the bus has "
                             f"{len(group.nodes)} modules")
        self.group, self.controller, self.config = group, controller, config
        self.sink = sink or (lambda topic, t, msg: None)
        self.on_ready, self.on_alive = on_ready, on_alive
        self.stats = LoopStats()
        self.dt = 1.0 / config.rate
        self.t = 0.0
        self._names = [f"module {n}" for n in group.nodes]  # /joints' arrays, by node id
        self.sensing = Sensing(estimator, tuple(group.nodes), self.event)
        # the still phase's cycles, before t = 0 (only with an estimator to calibrate)
        self._still_cycles = max(1, int(round(config.still * config.rate)))
        if self.sensing.on:
            self.t = -self._still_cycles * self.dt
        self._since = self.dt  # s since the last cycle's SYNC
        self.still_time = 0.0  # s the still phase took (before t = 0)

    # ------------------------------------------------------------------ helpers
    def event(self, kind: str, text: str, level: str = "info", **extra) -> None:
        self.sink("/events", self.t, {"level": level, "kind": kind, "text": text, **extra})

    def _timeout(self) -> float:
        c = self.config
        return c.lockstep_timeout if c.mode == "lockstep" else c.feedback_fraction * self.dt

    def _limit(self, setpoints: np.ndarray) -> np.ndarray:
        """Clamp to the position limits and to one cycle's travel at speed_limit."""
        lim = self.config.limits
        if lim is None:
            self._sent = setpoints
            return setpoints
        # np.clip's bits, without its Python wrapper's cost (every cycle)
        out = np.minimum(np.maximum(setpoints, lim.position_min), lim.position_max)
        if self._sent is not None:
            step = lim.speed_limit * self.dt
            out = np.minimum(np.maximum(out, self._sent - step), self._sent + step)
        changed = np.abs(out - setpoints) > 1e-12
        if np.count_nonzero(changed):  # (count_nonzero: a quarter of .any()'s cost)
            if not (self.stats.limited or self._tally["limited"]):
                self.event("limited", f"setpoints of node(s) {self._nodes(changed)} clamped to "
                           "the modules' position or speed limits", level="warning")
            self._tally["limited"] += int(changed.sum())
        self._sent = out
        return out

    def _nodes(self, mask: np.ndarray) -> list[int]:
        return [self.group.nodes[i] for i in np.flatnonzero(mask)]

    def _cycle(self, setpoints: np.ndarray, limit: bool = True):
        if limit:
            setpoints = self._limit(setpoints)
        fb = self.group.cycle(setpoints, timeout=self._timeout())
        usable = fb.fresh
        lim = self.config.limits
        if lim is not None:
            wild = fb.fresh & (np.abs(fb.torque) > self.config.implausible * lim.torque_limit)
            if np.count_nonzero(wild):
                self._tally["implausible"] += int(wild.sum())
                nodes = self._nodes(wild)
                self.event("implausible", f"torque of node(s) {nodes} beyond "
                           f"{self.config.implausible:g} x torque_limit: not used",
                           level="warning", nodes=nodes)
                usable = fb.fresh & ~wild
        missing = ~usable
        self._tally["missing"] = int(np.count_nonzero(missing))
        self._missing_run = np.where(missing, self._missing_run + 1, 0)
        self._torque = np.where(usable, fb.torque, self._torque)
        return fb

    def _tripped(self, fb) -> list[int]:
        """Modules whose fresh feedback says they stopped obeying: fault, e-stop, watchdog,
        or no longer enabled (a module that rebooted comes back DISABLED, and limp)."""
        bad = ((fb.status & TRIPPED) != 0) | ((fb.status & ENABLED) == 0)
        return self._nodes(bad & fb.fresh)

    def _lost(self) -> list[int]:
        return self._nodes(self._missing_run >= self.config.lost_after)

    # ------------------------------------------------------------------ the run
    def run(self, stop: threading.Event | None = None) -> LoopResult:
        """Enable, run, stop; whatever goes wrong inside, the modules end disabled."""
        try:
            return self._run(stop or threading.Event())
        except BaseException as exc:
            self.event("error", f"the loop failed: {exc!r}; disabling the modules", level="error")
            self._safe_stop()
            raise

    def _run(self, stop: threading.Event) -> LoopResult:
        c, ctl, dt = self.config, self.controller, self.dt
        start_pose, theta_d = self._start()
        ramp_cycles = int(round(c.ramp * c.rate))
        total = ramp_cycles + int(round(c.duration * c.rate)) if np.isfinite(c.duration) else None
        reason = "finished"
        realtime = c.mode == "realtime"
        t0 = time.perf_counter()
        k = 0
        last_start = None
        alive_every = max(1, int(c.rate))
        while total is None or k < total:
            if stop.is_set():
                reason = "stopped"
                break
            deadline = t0 + k * dt
            if realtime:
                sleep_until(deadline)
            start = time.perf_counter()
            blend = min(1.0, k / ramp_cycles) if ramp_cycles else 1.0
            setpoints = start_pose + blend * (theta_d - start_pose)
            failed = self._not_finite(setpoints)
            if failed is None:
                try:
                    fb = self._cycle(setpoints)
                except (DriverError, can.CanError, OSError) as exc:  # the bus or its peer died
                    if getattr(exc, "log_unwritable", False):  # the log, met in the raw
                        raise  # frames' tap: the environment's, not the bus's (run_log)
                    failed = self._bus_lost(exc)
                else:
                    setpoints = self._sent  # as limited and sent
                    failed = self._stopped_by(fb)
            if failed is not None:
                self._count({"cycle": k, "phase": "stop"}, start)  # the cycle that stopped it
                return failed
            skipped = 0
            if realtime:
                behind = time.perf_counter() - (deadline + dt)
                skipped = max(0, int(behind // dt) + 1) if behind > 0 else 0
            obs = self.sensing.observe(fb, -self._torque, self._since)
            theta_d = ctl.step(obs, dt * (1 + skipped))
            self._since = dt * (1 + skipped)
            done = time.perf_counter()
            self._record(k, fb, setpoints, start, done, deadline if realtime else None,
                         last_start, skipped)
            last_start = start
            if skipped:
                self.event("overrun", f"cycle {k} ran {skipped} period(s) late", level="warning")
            k += 1 + skipped
            self.t = k * dt
            if self.on_alive and k % alive_every == 0:
                self.on_alive()
        self._ramp_down(setpoints, realtime, t0, k)
        self.group.disable()
        self.event("stop", f"{reason}: ramped to straight and disabled")
        failed = self.stats.verdict(c.max_overrun_fraction)
        if failed:
            self.event("rate", f"the run failed its rate: {failed}", level="error")
            return LoopResult(False, failed, self.stats, self.t)
        return LoopResult(True, reason, self.stats, self.t)

    def _start(self) -> tuple[np.ndarray, np.ndarray]:
        """Enable the modules where they stand; (their pose, the controller's first setpoints)."""
        ctl, c = self.controller, self.config
        self._has_mode = ctl.mode is not None
        n = ctl.n_joints
        self._missing_run = np.zeros(n, dtype=int)
        self._torque = np.zeros(n)
        self._sent = None  # the setpoints last sent, for the host's rate limit
        self._tally = {"missing": 0, "implausible": 0, "limited": 0}  # this cycle's, till counted
        if self.sensing.on:
            self._still()
        self.group.enable()
        began = time.perf_counter()
        first = self._cycle(np.full(n, np.nan), limit=False)  # where the joints stand
        self._count({"cycle": -1, "phase": "start", "modules": n}, began)
        start_pose = np.where(first.fresh, first.position, 0.0)
        self._sent = start_pose.copy()
        theta_d = ctl.reset(0.0)
        self.event("start", f"{ctl.name} on {n} modules, {c.mode} at {c.rate:g} Hz")
        if self.on_ready:
            self.on_ready()
        return start_pose, theta_d

    def _still(self) -> None:
        """The still phase: SYNCs alone, for `still` seconds, with the modules disabled (limp,
        where they were put down), their IMU samples to the estimator; on the realtime clock
        in a realtime run. It comes before the run's t = 0: its cycles are at negative t."""
        c, cycles = self.config, self._still_cycles
        t0 = time.perf_counter()
        for k in range(cycles):
            self.t = (k - cycles) * self.dt
            if c.mode == "realtime":
                sleep_until(t0 + k * self.dt)
            fb = self.group.cycle(None, timeout=self._timeout())
            self.sensing.still(fb)
        self.t = 0.0
        self.still_time = cycles * self.dt
        self.sensing.start(fb, self.still_time)

    def _not_finite(self, setpoints: np.ndarray) -> LoopResult | None:
        """A safe stop for a controller output that is not finite (never a "keep" on the wire)."""
        if np.count_nonzero(np.isfinite(setpoints)) == len(setpoints):
            return None
        bad = self._nodes(~np.isfinite(setpoints))
        self.event("controller", f"{self.controller.name} gave setpoints that are not finite "
                   f"for node(s) {bad}: safe stop", level="error", nodes=bad)
        self._safe_stop()
        return LoopResult(False, f"controller output not finite for {bad}", self.stats, self.t)

    def _stopped_by(self, fb) -> LoopResult | None:
        """A safe stop for a lost module, or one that reports it stopped obeying."""
        lost = self._lost()
        if lost:
            self.event("lost", f"no usable feedback from node(s) {lost} for "
                       f"{self.config.lost_after} cycles: safe stop", level="error", nodes=lost)
            self._safe_stop()
            return LoopResult(False, f"lost module(s) {lost}", self.stats, self.t)
        tripped = self._tripped(fb)
        if tripped:
            self.event("tripped", f"node(s) {tripped} report a fault, an e-stop, a watchdog "
                       "expiry or no longer being enabled (a reboot): safe stop",
                       level="error", nodes=tripped)
            self._safe_stop()
            return LoopResult(False, f"module(s) {tripped} tripped", self.stats, self.t)
        return None

    def _count(self, record: dict, began: float | None = None,
               deadline: float | None = None) -> None:
        """A cycle's /loop record, with this cycle's tally: into the stats and to the sink.
        Records of the start and the ramp-out are timed here, from `began`."""
        if "execution" not in record:
            record.update(execution=time.perf_counter() - began if began else 0.0,
                          realtime=deadline is not None,
                          lateness=began - deadline if deadline is not None else 0.0,
                          period=0.0, skipped=0)
        record.update(self._tally)
        self._tally = {"missing": 0, "implausible": 0, "limited": 0}
        self.stats.add(record, len(self.group.nodes))
        self.sink("/loop", self.t, record)

    def _record(self, k, fb, setpoints, start, done, deadline, last_start, skipped) -> None:
        ctl, t = self.controller, self.t
        self._joints(t, setpoints, fb, "run")
        self.sink("/shape", t, {"names": list(ctl.names), "sigma_0": ctl.sigma_0.tolist(),
                                "sigma_d": ctl.sigma_d.tolist(), "force": ctl.force.tolist(),
                                "projected": ctl.projected.tolist()})
        if self._has_mode:  # a gait with a mode of its own (controller.obstacle: unjamming)
            self.sink("/mode", t, ctl.mode)
        for topic, message in self.sensing.messages(fb, self._names):
            self.sink(topic, t, message)
        self._count({"cycle": k, "phase": "run", "execution": done - start,
                     "realtime": deadline is not None,
                     "lateness": (start - deadline) if deadline is not None else 0.0,
                     "period": (start - last_start) if last_start is not None else 0.0,
                     "skipped": skipped})

    def _joints(self, t: float, setpoints, fb, phase: str) -> None:
        """A cycle's /joints record: the setpoints sent and the feedback, by module."""
        self.sink("/joints", t, joints_message(self._names, fb.values, fb.fresh, phase,
                                               setpoints))

    def _ramp_down(self, setpoints: np.ndarray, realtime: bool, t0: float, k: int) -> None:
        """Blend the setpoints to straight over `ramp`, still watching the feedback."""
        c, dt = self.config, self.dt
        steps = int(round(c.ramp * c.rate))
        for i in range(1, steps + 1):
            deadline = t0 + (k + i) * dt if realtime else None
            if realtime:
                sleep_until(deadline)
            began = time.perf_counter()
            fb = self._cycle((1.0 - i / steps) * setpoints)
            self._joints(self.t, self._sent, fb, "stop")
            if self.sensing.on:  # the estimate follows the body to the end
                self.sensing.observe(fb, -self._torque, dt)
                for topic, message in self.sensing.messages(fb, self._names):
                    self.sink(topic, self.t, message)
            self._count({"cycle": k + i - 1, "phase": "stop"}, began, deadline)
            self.t += dt
            if self._lost():
                self.event("lost", f"no feedback from node(s) {self._lost()} while stopping",
                           level="error", nodes=self._lost())
                break

    def _bus_lost(self, exc: BaseException) -> LoopResult:
        """A safe stop for a bus that failed under the loop: its peer (a hub, a cannelloni
        stream, an adapter) went away. Nothing can reach the modules now; their watchdogs stop
        them. Said in a line: the words of the first ConnectionError among the causes (a
        peer that went away names itself: sea_modules' PeerClosed), or of the innermost."""
        while exc.__cause__ is not None and not isinstance(exc, ConnectionError):
            exc = exc.__cause__
        why = str(exc) or type(exc).__name__
        self._safe_stop(quiet=True)  # tried all the same: a bus can fail one way only
        self.event("bus", f"the bus failed ({why}): the modules' watchdogs stop them",
                   level="error")
        return LoopResult(False, f"lost the bus ({why})", self.stats, self.t)

    def _safe_stop(self, quiet: bool = False) -> None:
        """Disable every module now, without waiting for confirmations: e-stopped modules stay
        latched, lost ones cannot answer, and the watchdog stops whoever misses this.
        `quiet`: a failure is no news (the bus is known to be gone)."""
        try:
            self.group.disable(wait=False)
        except Exception as exc:  # the modules' watchdogs stop them anyway
            if not quiet:
                self.event("error", f"disable failed during the safe stop: {exc!r}",
                           level="error")
