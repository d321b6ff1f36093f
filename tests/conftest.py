"""Shared test set-up: hypothesis profiles, unique virtual channels, the simulated snake, a short
run's log."""

from __future__ import annotations

import os
import uuid

import pytest
from hypothesis import HealthCheck, settings

# CI: a fixed example sequence (a failure reproduces), still hundreds of examples per test.
# No per-example deadline: these are properties of the math, not timings, and a loaded machine
# (two suites side by side) made numpy examples overrun hypothesis's default 200 ms.
settings.register_profile("ci", derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@pytest.fixture
def channel() -> str:
    """A virtual bus spec no other test shares."""
    return f"virtual:test-{uuid.uuid4().hex[:10]}"


@pytest.fixture
def snake(channel):
    """18 simulated modules (lockstep, 100 Hz) and a ModuleGroup that has discovered them."""
    from sea_modules import ModuleGroup
    from sea_modules.bus import open_bus
    from sim.bus.server import SimulatedModules

    bus = open_bus(channel)
    sim = SimulatedModules(bus, "snake18", rate=100.0).start()
    group = ModuleGroup(channel, range(1, 19), feedback_timeout=0.2)
    group.discover(strict=True)
    try:
        yield sim, group
    finally:
        group.close()
        sim.stop()
        bus.shutdown()


def logged_run(tmp_path_factory, world: str, duration: float, ramp: float):
    """The log of a lockstep run of the default controller on `world` (`sea control --sim`)."""
    from tools.cli import main
    path = tmp_path_factory.mktemp("run") / "run.mcap"
    assert main(["control", "--sim", world, "--duration", str(duration), "--ramp", str(ramp),
                 "--quiet", "--log", str(path)]) == 0
    return path


@pytest.fixture(scope="session")
def run_log(tmp_path_factory):
    """A short embedded run's log (1 s between 0.2 s ramps, read only): every channel, zstd
    chunks, Foxglove's protobuf messages."""
    return logged_run(tmp_path_factory, "pegs:1", 1, 0.2)


@pytest.fixture(scope="session")
def chunked_log(tmp_path_factory):
    """A 4 s run on the ideal modules: a dozen chunks (read only)."""
    return logged_run(tmp_path_factory, "ideal", 4, 0.5)


@pytest.fixture(scope="session")
def pegs_log(tmp_path_factory):
    """14 s in pegs:1 after a 1 s ramp: two whole wave periods (read only)."""
    return logged_run(tmp_path_factory, "pegs:1", 14, 1)


@pytest.fixture
def module_frames(monkeypatch):
    """`record()` returns a fresh list that gets every frame the in-process modules send from
    then on, as (arbitration id, data), but the heartbeats, which they time on the wall clock."""
    from sea_modules.protocol import HEARTBEAT
    from sim.bus import inprocess
    lists: list[list] = [[]]
    one, many = inprocess.HostEnd.answer, inprocess.HostEnd.answer_all

    def keep(msg) -> None:
        if not HEARTBEAT.base_id <= msg.arbitration_id <= HEARTBEAT.base_id + 0x7F:
            lists[-1].append((msg.arbitration_id, bytes(msg.data)))

    def answer(end, msg) -> None:
        keep(msg)
        one(end, msg)

    def answer_all(end, msgs) -> None:
        for msg in msgs:
            keep(msg)
        many(end, msgs)
    monkeypatch.setattr(inprocess.HostEnd, "answer", answer)
    monkeypatch.setattr(inprocess.HostEnd, "answer_all", answer_all)

    def record() -> list:
        lists.append([])
        return lists[-1]
    return record
