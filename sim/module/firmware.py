"""The module firmware model: protocol v1.1 as a module implements it (docs/protocol.md).

One `ModuleFirmware` runs every simulated module of a robot: per-module state lives in numpy
arrays, frames are handled one at a time in arrival order, exactly as N separate modules on one
bus would see them. It is the contract for real module firmware too; `docs/protocol.md`
describes the same behaviour in prose.

Time: `now` is the module clock (simulated time in lockstep, wall time in realtime); it drives
the watchdog and uptime. Heartbeats are scheduled on the caller's wall clock (`tick`).

Versions: every module speaks v1.1 and carries an IMU, unless it is one of `v1_nodes` (protocol
v1.0: no IMU frames, and the v1.1 registers unknown) or of `imu_less` (v1.1 without the part:
`sensors` says 0 and `imu_divider` stays 0).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from sea_modules.protocol import (
    CONFIG_REQ, FAULT, FEEDBACK, GROUP_POS, HEARTBEAT, ID_ASSIGN, ID_RSP, NMT, POS_CMD,
    PROTOCOL_MINOR, PROTOCOL_VERSION, REGISTERS, SYNC, ConfigStatus, FaultCode, InvalidFrame, Nmt,
    SafeMode, Sensor, State, classify,
)

from .firmware_kernel import FirmwareKernel
from .imu import ImuErrors, ImuModel
from .registers import Registers
from .reporting import Reporting
from .setpoints import Setpoints
from .signals import LIMP, POSITION, Physics, Sensors
from .supervision import Supervision

Send = Callable[[int, bytes], None]
SendAll = Callable[[list[tuple[int, bytes]]], None]


class ModuleFirmware(Supervision, Reporting, Setpoints, Registers):
    """The firmware of modules `nodes` (node i drives backend joint i)."""

    def __init__(self, nodes: Sequence[int], backend: Physics, send: Send,
                 serial_base: int = 0x5EA00000, faults=None, lockstep: bool = False,
                 send_all: SendAll | None = None, v1_nodes: Sequence[int] = (),
                 imu_less: Sequence[int] = (), imu_errors: ImuErrors | None = None,
                 imu_seed: int = 0) -> None:
        self.nodes = np.asarray(nodes, dtype=int)
        if len(self.nodes) != backend.n:
            raise ValueError(f"{len(self.nodes)} nodes for a backend of {backend.n} joints")
        self.n = len(self.nodes)
        stray = sorted((set(v1_nodes) | set(imu_less)) - set(self.nodes.tolist()))
        if stray:
            raise ValueError(f"nodes {stray} are not among the modules "
                             f"{self.nodes[0]}..{self.nodes[-1]}")
        # what each module is (kept across reboots): its protocol's minor version, its IMU
        self.minor = np.where(np.isin(self.nodes, list(v1_nodes)), 0, PROTOCOL_MINOR)
        self.has_imu = (self.minor > 0) & ~np.isin(self.nodes, list(imu_less))
        self.imu = ImuModel(self.n, imu_errors, imu_seed)
        self.backend = backend
        self.send = send
        # the frames the modules send at once (FEEDBACK at a SYNC, the heartbeats due): in
        # order, each as `send` would, in one call where the bus takes them so
        self.send_all = send_all or self._one_by_one
        self._index_nodes()
        self._everyone = np.ones(self.n, dtype=bool)  # who hears a frame on a healthy bus
        self._everyone.flags.writeable = False
        self.serial = serial_base + self.nodes
        self.clock = 1 if lockstep else 0  # the `clock` register: how this simulator is paced
        self._power_on(np.ones(self.n, dtype=bool), now=0.0)
        self._next_heartbeat = np.zeros(self.n)
        self._next_due = 0.0  # its minimum: `tick` after every frame looks at this first
        self.frames_invalid = np.zeros(self.n, dtype=np.int64)  # survives nothing: reset clears
        self.frames_received = np.zeros(self.n, dtype=np.int64)
        self.watchdog_trips = np.zeros(self.n, dtype=np.int64)
        self.commands_refused = np.zeros(self.n, dtype=np.int64)
        self.faults = faults  # sim.module.faults.FaultInjector: falsifies the encoders
        if faults is not None:
            faults.bind(self.nodes, self.config["spring_k"])
        first = backend.sense()
        self._enc_output = first.output_angle.copy()  # stuck-encoder supervision
        self._kernel = FirmwareKernel(self)  # the common case of a SYNC, compiled

    # ------------------------------------------------------------------ power-on and reset
    def _power_on(self, mask: np.ndarray, now: float) -> None:
        if not hasattr(self, "config"):
            self.config = {r.name: np.full(self.n, float(r.default)) for r in REGISTERS}
            self.state = np.full(self.n, int(State.BOOT))
            self.fault = np.zeros(self.n, dtype=int)
            self.safe_watchdog = np.zeros(self.n, dtype=bool)
            self.setpoint = np.zeros(self.n)
            self.velocity_ff = np.zeros(self.n)
            self.torque_ff = np.zeros(self.n)
            self.fresh_setpoint = np.zeros(self.n, dtype=bool)
            self.last_setpoint = np.zeros(self.n)
            self.hold = np.zeros(self.n)
            self.limited = np.zeros(self.n, dtype=bool)
            self.boot_time = np.zeros(self.n)
            self.cycle = np.zeros(self.n, dtype=int)  # last SYNC cycle each module heard
            self.syncs = np.zeros(self.n, dtype=int)
        for r in REGISTERS:
            self.config[r.name][mask] = float(r.default)
        self.config["serial_number"][:] = self.serial
        self.config["clock"][:] = self.clock
        self.config["protocol_minor"][:] = self.minor
        self.config["sensors"][:] = np.where(self.has_imu, int(Sensor.IMU), 0)
        self.state[mask] = int(State.BOOT)
        self.fault[mask] = 0
        self.safe_watchdog[mask] = False
        self.fresh_setpoint[mask] = False
        self.boot_time[mask] = now

    def boot(self, now: float, wall: float) -> None:
        """Power on every module: boot-up frame (state BOOT), then DISABLED."""
        everyone = np.ones(self.n, dtype=bool)
        self._reboot(everyone, now, wall)

    def _reboot(self, mask: np.ndarray, now: float, wall: float) -> None:
        self._power_on(mask, now)
        self.imu.power_on(mask, now)
        for i in np.flatnonzero(mask):
            self.frames_invalid[i] = self.frames_received[i] = 0
            self.watchdog_trips[i] = self.commands_refused[i] = 0
            self._heartbeat(i, now)  # the boot-up frame
        self._set_state(mask, State.DISABLED, now, wall)

    # ------------------------------------------------------------------ outgoing frames
    def _heartbeat(self, i: int, now: float) -> None:
        uptime = int(max(0.0, now - self.boot_time[i]) * 1000) & 0xFFFFFFFF
        self.send(HEARTBEAT.frame_id(int(self.nodes[i])),
                  HEARTBEAT.encode(state=int(self.state[i]), fault=int(self.fault[i]),
                                   uptime_ms=uptime, protocol_version=PROTOCOL_VERSION))

    def _heartbeats(self, due: np.ndarray, now: float) -> None:
        """`_heartbeat` for the modules in `due` (column indices, in order), their payloads
        encoded in one numpy pass: the same bytes (a state or fault code that HEARTBEAT cannot
        carry goes to `encode`, which says so)."""
        rec = np.zeros(len(due), dtype=HEARTBEAT.dtype)
        rec["state"] = self.state[due]
        rec["fault"] = self.fault[due]
        # int() of a non-negative float truncates, as astype does
        rec["uptime_ms"] = (np.maximum(0.0, now - self.boot_time[due]) * 1000).astype(np.int64) \
            & 0xFFFFFFFF
        rec["protocol_version"] = PROTOCOL_VERSION
        carried = (rec["state"] == self.state[due]) & (rec["fault"] == self.fault[due]) \
            & HEARTBEAT.valid_batch(rec)  # representable, and what decode would accept
        if np.count_nonzero(carried) != len(due):
            for i in due.tolist():
                self._heartbeat(i, now)
            return
        payload, ids, n = rec.tobytes(), self._heartbeat_ids, HEARTBEAT.length
        self.send_all([(ids[i], payload[n * k:n * (k + 1)]) for k, i in enumerate(due.tolist())])

    def _fault_frame(self, i: int, code: FaultCode, detail: int) -> None:
        self.send(FAULT.frame_id(int(self.nodes[i])),
                  FAULT.encode(code=int(code), detail=int(detail) & 0xFFFFFFFF,
                               cycle=int(self.cycle[i]), state=int(self.state[i])))

    def _set_state(self, mask: np.ndarray, state: State, now: float, wall: float) -> None:
        """Move the masked modules to `state`, update their servos, announce the change."""
        changed = mask & (self.state != int(state))
        if not changed.any():
            return
        self.state[changed] = int(state)
        if state == State.ENABLED:  # hold where the motor is: enabling never moves the joint
            motor = self.sense().motor_angle
            self.setpoint[changed] = motor[changed]
            self.velocity_ff[changed] = self.torque_ff[changed] = 0.0
            self.last_setpoint[changed] = now
        if state == State.SAFE:
            self.hold[changed] = self.sense().motor_angle[changed]
        if state != State.SAFE:
            self.safe_watchdog[changed] = False
        if state in (State.DISABLED, State.ENABLED):
            self.fault[changed] = 0
        self._apply()
        for i in np.flatnonzero(changed):
            self._heartbeat(i, now)
            self._next_heartbeat[i] = wall + self.config["heartbeat_ms"][i] / 1000.0

    def _apply(self) -> None:
        """Hand each module's servo command to the physics: ENABLED tracks the (limited)
        setpoint, SAFE holds or goes limp as configured, every other state is limp."""
        c = self.config
        self.limited, motor_target, mode, vff = self._kernel.apply() or self._servo_commands()
        self.backend.command(mode, motor_target, vff, c["speed_limit"], c["torque_limit"])

    def _servo_commands(self):
        """_apply's arrays in numpy: (limited, motor target, servo mode, velocity ff)."""
        c = self.config
        enabled = self.state == int(State.ENABLED)
        safe_hold = (self.state == int(State.SAFE)) & (c["safe_mode"] == int(SafeMode.DAMPED_HOLD))
        # np.clip's bits, without its Python wrapper's cost
        target = np.minimum(np.maximum(self.setpoint, c["position_min"]), c["position_max"])
        limited = enabled & (target != self.setpoint)
        motor_target = np.where(enabled, target + self.torque_ff / c["spring_k"], self.hold)
        mode = np.where(enabled | safe_hold, POSITION, LIMP)
        vff = np.where(enabled, self.velocity_ff, 0.0)
        return limited, motor_target, mode, vff

    # ------------------------------------------------------------------ incoming frames
    def handle(self, arbitration_id: int, data: bytes, now: float, wall: float,
               extended: bool = False, hear: np.ndarray | None = None) -> bool:
        """Act on one received frame; `hear` masks the modules that receive it (None: all, as
        on a healthy bus). Returns True for a well-formed SYNC (the caller may step physics),
        whoever heard it."""
        if extended:
            return False  # not protocol v1 traffic: another device's
        heard = self._everyone if hear is None else hear
        hit = classify(arbitration_id)
        if hit is None:
            i = self.col.get(arbitration_id & 0x7F)
            if i is not None and heard[i]:
                self.frames_invalid[i] += 1  # unknown function addressed to this module
            return False
        spec, address = hit
        if spec.sender == "module":
            return False  # another module's frame
        if spec is SYNC:
            return self._on_sync(data, now, wall, heard)
        if spec is GROUP_POS:
            self._on_group(address, data, now, heard)
        elif spec is NMT:
            self._on_nmt(data, now, wall, heard)
        elif spec is ID_ASSIGN:
            self._on_id_assign(data, now, heard)
        else:
            i = self.col.get(address)
            if i is None or not heard[i]:
                return False  # for a module that is not ours, or one that did not hear it
            if spec is POS_CMD:
                self._on_pos_cmd(i, data, now)
            elif spec is CONFIG_REQ:
                self._on_config(i, data)
        return False

    def _on_nmt(self, data: bytes, now: float, wall: float, heard: np.ndarray) -> None:
        try:
            v = NMT.decode(data)
        except InvalidFrame:
            target = data[1] if len(data) == 2 else 0
            self._count_invalid(self._targets(target) & heard)
            return
        mask = self._targets(v["node"]) & heard
        if not mask.any():
            return
        self.frames_received[mask] += 1
        cmd, st = Nmt(v["command"]), self.state
        if cmd == Nmt.ESTOP:
            newly = mask & (st != int(State.ESTOP))
            self._set_state(mask, State.ESTOP, now, wall)
            for i in np.flatnonzero(newly):
                self._fault_frame(i, FaultCode.ESTOP, 0)
            return
        estopped = mask & (st == int(State.ESTOP))
        if cmd == Nmt.ENABLE:
            ok = mask & (st == int(State.DISABLED))
            self._refuse(mask & ~ok & (st != int(State.ENABLED)))
            self._set_state(ok, State.ENABLED, now, wall)
        elif cmd == Nmt.DISABLE:
            ok = mask & np.isin(st, [int(State.ENABLED), int(State.SAFE)])
            self._refuse(mask & np.isin(st, [int(State.FAULT), int(State.ESTOP)]))
            self._set_state(ok, State.DISABLED, now, wall)
        elif cmd == Nmt.CLEAR:
            ok = mask & np.isin(st, [int(State.FAULT), int(State.SAFE), int(State.ESTOP)])
            self._set_state(ok, State.DISABLED, now, wall)
        elif cmd == Nmt.RESET:
            self._refuse(estopped)  # e-stop survives a reset: only CLEAR releases it
            if (mask & ~estopped).any():
                self._reboot(mask & ~estopped, now, wall)

    def _on_id_assign(self, data: bytes, now: float, heard: np.ndarray) -> None:
        """A new node id for the module with this serial number, only while DISABLED. The id
        is kept across reboots (a real module stores it in flash). Answered with ID_RSP from
        the id the module has afterwards, then a heartbeat from it."""
        try:
            v = ID_ASSIGN.decode(data)
        except InvalidFrame:
            return  # addressed by serial: no module can tell it was meant for it
        for i in np.flatnonzero((self.serial == v["serial"]) & heard):
            i = int(i)
            self.frames_received[i] += 1
            previous = int(self.nodes[i])
            status = ConfigStatus.OK
            if self.state[i] != int(State.DISABLED):
                status = ConfigStatus.WRONG_STATE
                self.commands_refused[i] += 1
            else:
                self.nodes[i] = v["node"]
                self._index_nodes()
            self.send(ID_RSP.frame_id(int(self.nodes[i])),
                      ID_RSP.encode(status=int(status), serial=int(self.serial[i]),
                                    previous=previous))
            if status == ConfigStatus.OK:
                self._heartbeat(i, now)

    def _targets(self, node: int) -> np.ndarray:
        return np.ones(self.n, dtype=bool) if node == 0 else (self.nodes == node)

    def _refuse(self, mask: np.ndarray) -> None:
        self.commands_refused[mask] += 1

    def _count_invalid(self, mask: np.ndarray) -> None:
        self.frames_invalid[mask] += 1

    def _one_by_one(self, frames: list[tuple[int, bytes]]) -> None:
        for arbitration_id, data in frames:
            self.send(arbitration_id, data)

    def _index_nodes(self) -> None:
        """Node id -> column, and the GROUP_POS slots built from it (again after an ID_ASSIGN)."""
        self.col = {int(node): i for i, node in enumerate(self.nodes)}
        self._feedback_ids = (FEEDBACK.base_id | self.nodes).tolist()
        self._heartbeat_ids = (HEARTBEAT.base_id | self.nodes).tolist()
        self._groups: dict[int, list[tuple[int, int]]] = {}  # _group_slots' cache

    # ------------------------------------------------------------------ SYNC
    def sense(self) -> Sensors:
        """The sensors as the module's encoders read them (a fault may falsify them)."""
        sensors = self.backend.sense()
        return sensors if self.faults is None else self.faults.sense(sensors)

    def _on_sync(self, data: bytes, now: float, wall: float, heard: np.ndarray) -> bool:
        if len(data) != SYNC.length:
            self._count_invalid(heard)
            return False
        self.sync(heard, data, now, wall)
        return True

    def sync(self, heard: np.ndarray, data: bytes, now: float, wall: float) -> None:
        """The modules in `heard` act on SYNC(data): supervise, sample, answer FEEDBACK,
        TELEMETRY and the IMU frames due, then apply their latched setpoints. Also the way in
        for a late SYNC."""
        self.frames_received[heard] += 1
        self.cycle[heard] = data[0]
        self.syncs[heard] += 1
        sensors = self.sense()
        if self.check(now, wall, sensors):
            sensors = self.sense()  # a trip has just changed the servo
        self._send_feedback(sensors, heard)
        self._send_telemetry(sensors, heard)
        self._send_imu(heard, data[0], now)
        self.fresh_setpoint[heard] = False
        self._apply()  # then apply the latched setpoint

    # ------------------------------------------------------------------ time
    def tick(self, now: float, wall: float, supervise: bool = False) -> None:
        """Periodic duties: heartbeats on the wall clock; with `supervise` (realtime, where the
        module clock runs between SYNCs) also the watchdog and temperature checks."""
        if supervise:
            self.check(now, wall)
        if wall < self._next_due:
            return
        due = np.flatnonzero(wall >= self._next_heartbeat)
        self._heartbeats(due, now)
        self._next_heartbeat[due] = wall + self.config["heartbeat_ms"][due] / 1000.0
        self._next_due = float(self._next_heartbeat.min())

    def next_duty(self) -> float:
        """Wall time of the next heartbeat."""
        return float(self._next_heartbeat.min())
