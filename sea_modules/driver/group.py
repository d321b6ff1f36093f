"""`ModuleGroup`: the host side of protocol v1.1 for a set of SEA modules on one bus.

One receiver thread owns `bus.recv()`: every frame goes through `_dispatch`, under one lock, so no
frame is lost to a race between a control cycle, a configuration transaction and discovery.
`cycle()` batches all modules (GROUP_POS frames, then SYNC) and waits on a condition until every
module's FEEDBACK for that cycle is in, with the IMU frames that are due, or the deadline passes
(docs/protocol.md, "The control cycle").

A bus whose `send()` returns only once the far side has answered declares it by being a
`LockstepBus` (sea_modules.protocol.lockstep), with a `frames_answered` count: the frames it
has queued for us so far. Then a cycle ends as soon as every answer to its SYNC has been read,
so feedback that was lost costs no wait: a lockstep run with frame loss stays as fast and as
deterministic as one without.
"""

from __future__ import annotations

import collections
import threading
from typing import Iterable

import can
import numpy as np

from ..bus import open_bus
from ..protocol import CYCLE_FRAMES, GROUP_POS, MAX_NODE, LockstepBus
from ..records import Counters, FaultEvent, Heartbeat
from .configuration import Configuration
from .cycling import Cycling
from .readings import CycleFrames
from .receiver import Receiver
from .states import States


class ModuleGroup(Receiver, Cycling, States, Configuration):
    """A group of modules, by node id in body order (index 0 = node of joint 0 = head).

    >>> with ModuleGroup("virtual:sim", nodes=range(1, 19)) as group:
    ...     group.discover().ok
    """

    def __init__(self, bus: can.BusABC | str, nodes: Iterable[int], *,
                 feedback_timeout: float = 0.01, config_timeout: float = 0.2,
                 config_retries: int = 2) -> None:
        self.nodes = _node_ids(nodes)
        self._own_bus = isinstance(bus, str)
        self.bus = open_bus(bus) if isinstance(bus, str) else bus
        self.feedback_timeout = feedback_timeout
        self.config_timeout = config_timeout
        if config_retries < 0:
            raise ValueError(f"config_retries must be 0 or more, got {config_retries}")
        self.config_retries = config_retries  # a lost CONFIG_RSP is asked for again
        self._synchronous = isinstance(self.bus, LockstepBus)
        self._send_batch = getattr(self.bus, "send_all", None)  # several frames, one write
        # frames an earlier reader took from a synchronous bus: ours are counted from here
        self._read_before = self.bus.frames_read if self._synchronous else 0
        self._settle_at: int | None = None  # _reads once all of a SYNC's answers are in
        self._reads = 0  # frames the receiver has read from the bus
        n = len(self.nodes)
        self._index = {node: i for i, node in enumerate(self.nodes)}
        # each of our modules' identifiers of the frames that answer a SYNC, to (the frame
        #   kind's slot, the module's column): the receiver's fast path
        self._rx_column = {spec.frame_id(node): (slot, i) for slot, spec in enumerate(CYCLE_FRAMES)
                           for node, i in self._index.items()}
        # GROUP_POS packing: which (group, slot) each module's setpoint goes into
        groups = sorted({(node - 1) // 4 for node in self.nodes})
        self._groups = groups
        self._group_row = np.array([groups.index((node - 1) // 4) for node in self.nodes])
        self._group_slot = np.array([(node - 1) % 4 for node in self.nodes])
        self._group_ids = [GROUP_POS.frame_id(g) for g in groups]

        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._send_lock = threading.Lock()
        self._cycle_lock = threading.Lock()
        self._counters = Counters(n)
        # the frames of the cycle being collected (guarded by _lock)
        self._collecting = False
        self._wire_cycle = 0
        self._rx = CycleFrames(n)
        self._rx_last_time = 0.0
        # the IMU frames' schedule: each module's imu_divider as configured (0: it sends none;
        #   a reboot puts it back to 0), and which modules stopped sending them
        self._imu_divider = np.zeros(n, dtype=np.int64)
        self._imu_lost = np.zeros(n, dtype=bool)
        self._imu_run = np.zeros(n, dtype=np.int64)
        self._cycle = 0
        # everything else the receiver learns
        self._heartbeats: dict[int, Heartbeat] = {}
        self._faults: collections.deque[FaultEvent] = collections.deque(maxlen=4096)
        self._config_rsp: dict[tuple[int, int], dict] = {}
        self._id_rsp: dict[int, dict] = {}  # serial -> ID_RSP values (and the node it came from)
        self._telemetry: dict[int, dict] = collections.defaultdict(dict)
        self._rx_error: BaseException | None = None
        self.last_bus_error: BaseException | None = None

        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._receive_loop, daemon=True,
                                        name=f"ModuleGroup-rx[{self.bus.channel_info}]")
        self._thread.start()

    def __enter__(self) -> "ModuleGroup":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the receiver; shut the bus down if the group opened it."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        if self._own_bus:
            self.bus.shutdown()

    @property
    def receiver_thread(self) -> threading.Thread:
        """The thread that owns `bus.recv()` (for profiling: bench/bus_cycle.py)."""
        return self._thread

    @property
    def n(self) -> int:
        return len(self.nodes)

    def faults(self, *, clear: bool = True) -> list[FaultEvent]:
        """FAULT frames received so far (and forget them, unless `clear` is False)."""
        with self._lock:
            events = list(self._faults)
            if clear:
                self._faults.clear()
        return events

    def telemetry(self, node: int) -> dict:
        """Latest TELEMETRY values of a node, all pages merged."""
        with self._lock:
            return dict(self._telemetry.get(node, {}))

    def counters(self) -> Counters:
        """A snapshot of the host-side counters."""
        with self._lock:
            return self._counters.copy()


def _node_ids(nodes: Iterable[int]) -> tuple[int, ...]:
    """The node ids, checked: distinct, non-empty, each 1..MAX_NODE."""
    ids = tuple(int(n) for n in nodes)
    if not ids or len(set(ids)) != len(ids):
        raise ValueError(f"nodes must be distinct and non-empty, got {ids}")
    if not all(1 <= n <= MAX_NODE for n in ids):
        raise ValueError(f"node ids must be 1..{MAX_NODE}, got {ids}")
    return ids
