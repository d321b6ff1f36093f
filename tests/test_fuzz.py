"""Fuzzing (docs/safety.md): 10^5 random frames each at the decoder, the module firmware and
the driver. Nothing escapes but the documented InvalidFrame; a frame a module counts as invalid
changes none of its state; the driver counts every frame it is handed."""

from __future__ import annotations

import pytest

import time

import can
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sea_modules import ModuleGroup
from sea_modules.protocol import InvalidFrame
from sea_modules.protocol.frames import FRAMES
from sim.bus.inprocess import pair
from sim.world.robots import robot
from sim.physics.backend import ideal_backend
from sim.module.firmware import ModuleFirmware
from sim.bus.server import SimulatedModules

N = 100_000  # random frames per property
BATCH, EXAMPLES = 1000, 10  # and hypothesis's share, which shrinks a failure to its frame
frames = st.lists(st.tuples(st.integers(0, 0x7FF), st.binary(max_size=8)),
                  min_size=BATCH, max_size=BATCH)


def random_frames(n: int, seed: int) -> list[tuple[int, bytes]]:
    """n frames of any id and 0 to 8 random bytes (numpy's generator: drawing them through
    hypothesis took 15 s of the suite for 10^5)."""
    rng = np.random.default_rng(seed)
    ids, sizes = rng.integers(0, 0x800, n), rng.integers(0, 9, n)
    data = rng.integers(0, 256, (n, 8), dtype=np.uint8)
    return [(int(a), data[i, :k].tobytes()) for i, (a, k) in enumerate(zip(ids, sizes))]


def _module_states(fw) -> np.ndarray:
    """Every module's state, setpoint and configuration registers: one column per module."""
    return np.vstack([fw.state, fw.setpoint, *fw.config.values()]).astype(float)


def decoder_and_firmware_survive(batch: list[tuple[int, bytes]]) -> None:
    """The decoder raises only InvalidFrame; a frame a module counts as invalid changes none of
    its state."""
    for i, (_, payload) in enumerate(batch):
        spec = FRAMES[i % len(FRAMES)]
        try:
            values = spec.decode(payload)
        except InvalidFrame:
            continue
        assert isinstance(values, dict) and len(payload) == spec.length
    spec = robot("snake18")
    fw = ModuleFirmware(spec.nodes, ideal_backend(spec), lambda arb, data: None)
    fw.boot(0.0, 0.0)
    for k, (arb, payload) in enumerate(batch):
        before_invalid = fw.frames_invalid.copy()
        before = _module_states(fw)
        fw.handle(arb, payload, now=0.001 * k, wall=0.001 * k)
        hit = np.flatnonzero(fw.frames_invalid > before_invalid)
        if hit.size:
            after = _module_states(fw)
            changed = hit[(after[:, hit] != before[:, hit]).any(axis=0)]
            assert not changed.size, (hex(arb), payload.hex(), changed.tolist())


@pytest.mark.slow
def test_random_frames_the_decoder_raises_only_invalid_frame_and_the_firmware_survives():
    decoder_and_firmware_survive(random_frames(N, seed=8))


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True)
@given(frames)
def test_the_same_under_hypothesis_which_shrinks_what_fails(batch):
    decoder_and_firmware_survive(batch)


def test_the_driver_counts_every_random_frame_and_still_works():
    host, sim = pair(lambda end: SimulatedModules(end, "snake18", mode="lockstep"))
    rng = np.random.default_rng(8)
    n = 100_000
    with ModuleGroup(host, range(1, 19), feedback_timeout=1.0) as group:
        group.discover(strict=True)
        before = group.counters().frames_received
        for _ in range(n):
            size = int(rng.integers(0, 9))
            msg = can.Message(arbitration_id=int(rng.integers(0, 0x800)),
                              data=rng.integers(0, 256, size).astype(np.uint8).tobytes(),
                              is_extended_id=False, timestamp=time.time())
            group._dispatch(msg)  # the receiver thread's own path for each frame
        counters = group.counters()
        # every fuzzed frame counted once; the real modules' heartbeats arrive meanwhile
        # (10 per second from 18 modules)
        assert n <= counters.frames_received - before < n + 1000
        assert counters.invalid_frames > 0
        # a fuzzed host is still a working host: enable and cycle with fresh feedback
        group.enable()
        fb = group.cycle(np.zeros(18))
        fb = group.cycle(np.zeros(18))
        assert fb.fresh.all()
    host.shutdown()
