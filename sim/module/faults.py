"""Fault injection in the simulated modules (issue 8): what goes wrong on a real bus and in a
real module, by module, amount and time window, seeded so that a run can be repeated.

| kind | VALUE | what the modules do |
|---|---|---|
| `drop` | probability | lose each frame they send |
| `duplicate` | probability | send each frame twice |
| `corrupt` | probability | send each frame one byte short (a malformed frame) |
| `delay` | seconds | send every frame that much later, in order |
| `silent` | - | send nothing (a module unplugged from the bus, still running) |
| `busoff` | - | the CAN controller goes bus-off: nothing sent or heard; the module goes FAULT (BUS_OFF, limp) and says so when it is back on the bus at the window's end |
| `reboot` | - | reboot once at the window's start: boot-up frame, then DISABLED |
| `stuck` | - | the output encoder freezes at its reading of the window's start |
| `spike` | N m | the motor-side encoder reads off by VALUE / spring_k: the reported deflection and torque jump by VALUE N m, the position does not |
| `nosync` | probability | miss each SYNC (no FEEDBACK that cycle) |
| `latesync` | seconds | hear each SYNC that much later |
| `imudead` | - | the IMU part stops answering: the module sends no IMU frames (v1.1) |
| `imustuck` | - | the IMU part freezes: its frames repeat the reading of the window's start |

Spec, as `sea sim --fault` takes it: `KIND:NODES[:VALUE][@START[-END]]`, NODES `3`, `3,5` or
`all`, times in s of module time (simulated time in lockstep). `drop:3:0.1@2-5` loses a tenth
of node 3's frames from 2 s to 5 s; `reboot:7@4` reboots node 7 at 4 s; `delay:2:0.015@1-1.1`
delays node 2's frames by 15 ms for 0.1 s.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from sea_modules.protocol import SYNC, classify

# what VALUE means for each kind, and whether the kind needs one
PROBABILITY, SECONDS, NEWTON_METRES, NONE = "probability", "seconds", "N m", None
KINDS: dict[str, str | None] = {
    "drop": PROBABILITY, "duplicate": PROBABILITY, "corrupt": PROBABILITY, "delay": SECONDS,
    "silent": NONE, "busoff": NONE, "reboot": NONE, "stuck": NONE, "spike": NEWTON_METRES,
    "nosync": PROBABILITY, "latesync": SECONDS, "imudead": NONE, "imustuck": NONE,
}
ONCE = ("reboot",)  # happen at the window's start
OUTGOING = ("drop", "duplicate", "corrupt")  # act on each frame a module sends, at random


@dataclass(frozen=True)
class Fault:
    kind: str
    nodes: tuple[int, ...] | None = None  # None: every module
    value: float = 1.0  # probability, seconds or N m, by kind (KINDS)
    start: float = 0.0
    end: float = math.inf

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"fault kind must be one of {', '.join(KINDS)}, not {self.kind!r}")
        unit = KINDS[self.kind]
        if unit == PROBABILITY and not 0.0 <= self.value <= 1.0:
            raise ValueError(f"a {self.kind} fault's value is a probability in 0..1, "
                             f"not {self.value}")
        if unit == SECONDS and not self.value > 0:
            raise ValueError(f"a {self.kind} fault's value is a delay in s > 0, not {self.value}")
        if unit == NEWTON_METRES and not math.isfinite(self.value):
            raise ValueError(f"a spike's value is a torque in N m, not {self.value}")
        if not self.end > self.start:
            raise ValueError(f"a fault's window must end after it starts ({self.start}..{self.end})")

    def applies(self, node: int, now: float) -> bool:
        return (self.nodes is None or node in self.nodes) and self.start <= now < self.end

    def mask(self, nodes: np.ndarray) -> np.ndarray:
        return np.ones(len(nodes), dtype=bool) if self.nodes is None else np.isin(nodes, self.nodes)

    def active(self, now: float) -> bool:
        return self.start <= now < self.end


def parse_fault(text: str) -> Fault:
    """`KIND:NODES[:VALUE][@START[-END]]` -> Fault; a ValueError names what is wrong."""
    try:
        head, _, window = text.partition("@")
        parts = head.split(":")
        if not 2 <= len(parts) <= 3:
            raise ValueError("expected KIND:NODES[:VALUE]")
        kind, nodes = parts[0], parts[1]
        if kind not in KINDS:
            raise ValueError(f"unknown kind {kind!r} (one of {', '.join(KINDS)})")
        chosen = None if nodes == "all" else tuple(int(n) for n in nodes.split(","))
        unit = KINDS[kind]
        if len(parts) == 3 and unit is NONE:
            raise ValueError(f"{kind} takes no value")
        if len(parts) == 2 and unit in (SECONDS, NEWTON_METRES):
            raise ValueError(f"{kind} needs a value in {unit}: {kind}:NODES:VALUE")
        value = float(parts[2]) if len(parts) == 3 else 1.0
        start, end = 0.0, math.inf
        if window:
            a, _, b = window.partition("-")
            start = float(a)
            end = float(b) if b else (start + 1e-9 if kind in ONCE else math.inf)
        elif kind in ONCE:
            raise ValueError(f"a {kind} needs a time: {kind}:NODES@T")
        return Fault(kind, chosen, value, start, end)
    except ValueError as exc:
        raise ValueError(f"--fault {text!r}: {exc} (KIND:NODES[:VALUE][@START[-END]], e.g. "
                         "drop:3:0.1@2-5, reboot:7@4 or delay:2:0.015@1-2)") from None


class FaultInjector:
    """Sits between the module firmware and the bus, and in the modules' sensors:

    - `send` filters what the modules send (drop, duplicate, corrupt, delay, silent, bus-off);
    - `hearing` says which modules hear a frame (bus-off, missed and late SYNC);
    - `sense` falsifies the encoders (stuck, spike);
    - `tick` fires what happens at a time (reboot, bus-off and its end, delayed frames and
      late SYNCs falling due).

    `counts[kind]` counts every fault that happened: frames for the frame faults, SYNCs for the
    SYNC faults, module-samples for the sensor faults, events for reboot and bus-off;
    `dropped[frame name]` and `delayed[frame name]` count the dropped and delayed frames by
    kind (a lost FEEDBACK is a missing feedback at the host, a lost HEARTBEAT is not).
    """

    def __init__(self, faults: Sequence[Fault], send: Callable[[int, bytes], None], *,
                 seed: int = 0):
        self.faults = list(faults)
        self._send = send
        self.rng = np.random.default_rng(seed)
        self.counts = {k: 0 for k in KINDS}
        self.dropped: dict[str, int] = {}
        self.delayed: dict[str, int] = {}
        self._fired: set[int] = set()  # faults whose start has been acted on
        self._ended: set[int] = set()  # bus-off windows that have ended
        self._delayed: list[tuple[float, int, bytes]] = []  # (due, id, data), in order
        self._held: dict[int, int] = {}  # node -> frames of it in _delayed
        self._last_due: dict[int, float] = {}  # node -> when its last held frame is due
        self._late_syncs: list[tuple[float, np.ndarray, bytes]] = []
        self._frozen: dict[int, np.ndarray] = {}  # stuck fault -> output reading at its start
        self.now = 0.0
        self.nodes: np.ndarray | None = None  # set by the modules (bind)
        self.spring_k: np.ndarray | None = None

    def bind(self, nodes: np.ndarray, spring_k: np.ndarray) -> None:
        """The modules' node ids (and their spring_k register, read live for spikes)."""
        self.nodes, self.spring_k = nodes, spring_k

    # ------------------------------------------------------------------ outgoing
    def send(self, arbitration_id: int, data: bytes) -> None:
        node = arbitration_id & 0x7F
        copies, payload, delay = 1, data, 0.0
        for f in self.faults:
            if not f.applies(node, self.now):
                continue
            if f.kind in ("silent", "busoff"):
                if f.kind == "silent":  # a bus-off counts once, as an event (tick)
                    self.counts["silent"] += 1
                self._count_frame(self.dropped, arbitration_id)
                return
            if f.kind == "delay":
                if not delay:  # overlapping delay windows delay a frame once
                    self.counts["delay"] += 1
                    self._count_frame(self.delayed, arbitration_id)
                delay = max(delay, f.value)
                continue
            if f.kind not in OUTGOING or self.rng.random() >= f.value:
                continue
            self.counts[f.kind] += 1
            if f.kind == "drop":
                self._count_frame(self.dropped, arbitration_id)
                return
            if f.kind == "duplicate":
                copies = 2
            elif f.kind == "corrupt" and payload:
                payload = payload[:-1]
        if delay > 0 or self._held.get(node):  # a delayed module's frames stay in order:
            due = self.now + delay  # none leaves before one it sent earlier
            if self._held.get(node):
                due = max(due, self._last_due[node])
            for _ in range(copies):
                self._delayed.append((due, arbitration_id, payload))
            self._held[node] = self._held.get(node, 0) + copies
            self._last_due[node] = due
            return
        for _ in range(copies):
            self._send(arbitration_id, payload)

    @staticmethod
    def _count_frame(table: dict[str, int], arbitration_id: int) -> None:
        hit = classify(arbitration_id)
        name = hit[0].name if hit else "unknown"
        table[name] = table.get(name, 0) + 1

    # ------------------------------------------------------------------ incoming
    def hearing(self, arbitration_id: int, data: bytes) -> np.ndarray | None:
        """Which modules hear this frame now (None: all of them). A SYNC that a module hears
        late is kept and handed back by `tick` when due."""
        nodes = self.nodes
        off_bus = [f for f in self.faults if f.kind == "busoff" and f.active(self.now)]
        is_sync = arbitration_id == SYNC.frame_id()
        if not off_bus and not is_sync:
            return None
        hear = np.ones(len(nodes), dtype=bool)
        for f in off_bus:
            hear &= ~f.mask(nodes)
        if not is_sync:
            return hear
        for f in self.faults:
            if f.kind not in ("nosync", "latesync") or not f.active(self.now):
                continue
            m = f.mask(nodes) & hear
            if f.kind == "nosync":
                m &= self.rng.random(len(nodes)) < f.value
            else:
                self._late_syncs.append((self.now + f.value, m.copy(), data))
            self.counts[f.kind] += int(m.sum())
            hear &= ~m
        return hear

    # ------------------------------------------------------------------ sensors
    def sense(self, sensors):
        """The sensors as the faulty encoders read them."""
        out = motor = None
        for i, f in enumerate(self.faults):
            if f.kind not in ("stuck", "spike") or not f.active(self.now):
                continue
            m = f.mask(self.nodes)
            self.counts[f.kind] += int(m.sum())
            if f.kind == "stuck":
                if i not in self._frozen:
                    self._frozen[i] = sensors.output_angle.copy()
                out = sensors.output_angle.copy() if out is None else out
                out[m] = self._frozen[i][m]
            else:
                motor = sensors.motor_angle.copy() if motor is None else motor
                motor[m] += f.value / self.spring_k[m]
        if out is None and motor is None:
            return sensors
        changes = {}
        if out is not None:
            changes.update(output_angle=out,
                           output_velocity=np.where(out != sensors.output_angle, 0.0,
                                                    sensors.output_velocity))
        if motor is not None:
            changes["motor_angle"] = motor
        return dataclasses.replace(sensors, **changes)

    def imu(self, gyro: np.ndarray, accel: np.ndarray, due: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The IMU readings as a faulty part gives them: a dead one sends nothing (its frames
        leave `due`), a stuck one repeats the reading of its window's start."""
        for i, f in enumerate(self.faults):
            if f.kind not in ("imudead", "imustuck") or not f.active(self.now):
                continue
            m = f.mask(self.nodes) & due
            self.counts[f.kind] += int(m.sum())
            if f.kind == "imudead":
                due = due & ~m
                continue
            if i not in self._frozen:
                self._frozen[i] = np.concatenate([gyro, accel], axis=1)
            frozen = self._frozen[i]
            gyro, accel = gyro.copy(), accel.copy()
            gyro[m], accel[m] = frozen[m, :3], frozen[m, 3:]
        return gyro, accel, due

    # ------------------------------------------------------------------ time
    def next_due(self) -> float:
        """Module time at which a delayed frame or a late SYNC falls due (inf: none)."""
        return min([d[0] for d in self._delayed] + [d[0] for d in self._late_syncs],
                   default=math.inf)

    def tick(self, now: float, *, reboot: Callable[[np.ndarray], None],
             bus_off: Callable[[np.ndarray, bool, float], None],
             late_sync: Callable[[np.ndarray, bytes], None]) -> None:
        """Advance the faults' clock to `now` and act on what falls due: reboots, bus-off
        (`bus_off(mask, True, 0)` going off, `bus_off(mask, False, seconds off)` coming back),
        late SYNCs, then delayed frames."""
        self.now = now
        for i, f in enumerate(self.faults):
            if f.kind in ONCE + ("busoff",) and i not in self._fired and now >= f.start:
                self._fired.add(i)
                mask = f.mask(self.nodes)
                self.counts[f.kind] += int(mask.sum())
                if f.kind == "reboot":
                    reboot(mask)
                else:
                    bus_off(mask, True, 0.0)
            if f.kind == "busoff" and i in self._fired and i not in self._ended and now >= f.end:
                self._ended.add(i)
                bus_off(f.mask(self.nodes), False, f.end - f.start)
        while self._late_syncs and self._late_syncs[0][0] <= now:
            _, mask, data = self._late_syncs.pop(0)
            late_sync(mask, data)
        if self._delayed and min(d[0] for d in self._delayed) <= now:
            ready = [d for d in self._delayed if d[0] <= now]
            self._delayed = [d for d in self._delayed if d[0] > now]
            for _, arbitration_id, data in ready:
                self._held[arbitration_id & 0x7F] -= 1
                self._send(arbitration_id, data)
