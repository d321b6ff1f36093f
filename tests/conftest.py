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
    from sim.server import SimulatedModules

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


@pytest.fixture(scope="session")
def run_log(tmp_path_factory):
    """A short embedded run's log (1 s between 0.2 s ramps, read only): every channel, zstd
    chunks, Foxglove's protobuf messages."""
    from tools.cli import main
    path = tmp_path_factory.mktemp("run") / "run.mcap"
    assert main(["control", "--sim", "pegs:1", "--duration", "1", "--ramp", "0.2", "--quiet",
                 "--log", str(path)]) == 0
    return path
