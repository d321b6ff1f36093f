"""Fault injection in the simulated modules (issue 8, first part): what goes wrong on a real
bus, by module, rate and time window, seeded so a run can be repeated.

| kind | what the modules do |
|---|---|
| `drop` | lose each frame they send with probability RATE |
| `duplicate` | send each frame twice with probability RATE |
| `corrupt` | send each frame one byte short with probability RATE (a malformed frame the host must count and ignore) |
| `silent` | send nothing at all in the window (a module off the bus) |
| `reboot` | reboot once at the window's start: boot-up frame, then DISABLED |

Spec, as `sea sim --fault` takes it: `KIND:NODES[:RATE][@START[-END]]`, NODES `3`, `3,5` or
`all`, times in s of module time (simulated time in lockstep). `drop:3:0.1@2-5` loses a tenth
of node 3's frames from 2 s to 5 s; `reboot:7@4` reboots node 7 at 4 s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

KINDS = ("drop", "duplicate", "corrupt", "silent", "reboot")


@dataclass(frozen=True)
class Fault:
    kind: str
    nodes: tuple[int, ...] | None = None  # None: every module
    rate: float = 1.0
    start: float = 0.0
    end: float = math.inf

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"fault kind must be one of {', '.join(KINDS)}, not {self.kind!r}")
        if not 0.0 <= self.rate <= 1.0:
            raise ValueError(f"a fault's rate is a probability in 0..1, not {self.rate}")
        if not self.end > self.start:
            raise ValueError(f"a fault's window must end after it starts ({self.start}..{self.end})")

    def applies(self, node: int, now: float) -> bool:
        return (self.nodes is None or node in self.nodes) and self.start <= now < self.end


def parse_fault(text: str) -> Fault:
    """`KIND:NODES[:RATE][@START[-END]]` -> Fault; a ValueError names what is wrong."""
    try:
        head, _, window = text.partition("@")
        parts = head.split(":")
        if not 2 <= len(parts) <= 3:
            raise ValueError("expected KIND:NODES[:RATE]")
        kind, nodes = parts[0], parts[1]
        chosen = None if nodes == "all" else tuple(int(n) for n in nodes.split(","))
        rate = float(parts[2]) if len(parts) == 3 else 1.0
        start, end = 0.0, math.inf
        if window:
            a, _, b = window.partition("-")
            start = float(a)
            end = float(b) if b else (start + 1e-9 if kind == "reboot" else math.inf)
        elif kind == "reboot":
            raise ValueError("a reboot needs a time: reboot:NODES@T")
        return Fault(kind, chosen, rate, start, end)
    except ValueError as exc:
        raise ValueError(f"--fault {text!r}: {exc} (KIND:NODES[:RATE][@START[-END]], e.g. "
                         "drop:3:0.1@2-5 or reboot:7@4)") from None


class FaultInjector:
    """Sits between the module firmware and the bus: `send` filters what the modules send,
    `tick` fires reboots. `counts[kind]` is every fault that happened."""

    def __init__(self, faults: Sequence[Fault], send: Callable[[int, bytes], None], *,
                 seed: int = 0):
        self.faults = list(faults)
        self._send = send
        self.rng = np.random.default_rng(seed)
        self.counts = {k: 0 for k in KINDS}
        self._rebooted: set[int] = set()
        self.now = 0.0

    def send(self, arbitration_id: int, data: bytes) -> None:
        node = arbitration_id & 0x7F
        copies, payload = 1, data
        for f in self.faults:
            if f.kind == "reboot" or not f.applies(node, self.now):
                continue
            if f.kind == "silent":
                self.counts["silent"] += 1
                return
            if self.rng.random() >= f.rate:
                continue
            self.counts[f.kind] += 1
            if f.kind == "drop":
                return
            if f.kind == "duplicate":
                copies = 2
            elif f.kind == "corrupt" and payload:
                payload = payload[:-1]
        for _ in range(copies):
            self._send(arbitration_id, payload)

    def tick(self, now: float, reboot: Callable[[np.ndarray], None], nodes: np.ndarray) -> None:
        """Advance the faults' clock to `now`; reboot the modules whose time has come."""
        self.now = now
        for i, f in enumerate(self.faults):
            if f.kind != "reboot" or i in self._rebooted or now < f.start:
                continue
            self._rebooted.add(i)
            mask = np.ones(len(nodes), dtype=bool) if f.nodes is None else np.isin(nodes, f.nodes)
            self.counts["reboot"] += int(mask.sum())
            reboot(mask)
