"""The firmware's compiled per-SYNC arithmetic (sim/module/_firmware.c,
sim/module/firmware_kernel.py) against
its numpy reference, on random module states: the same bits where it answers, and where it
does not (a trip, a NaN, a state out of range) it changes nothing and the numpy path takes
over. Then whole runs: the simulated modules give the same frames with and without it."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.module import firmware_kernel
from sim.module.faults import Fault
from sim.module.firmware import ModuleFirmware
from sim.world.robots import robot
from sim.physics.backend import ideal_backend
from sim.module.signals import Sensors

pytestmark = pytest.mark.skipif(not firmware_kernel.available(),
                                reason="sim/module/_firmware.c is not built (no C compiler at install) or SEA_SIM_NUMPY=1")

N = 18
SPEC = robot("snake18")
# angles near the FEEDBACK encodings' saturation (3.2767 rad of position, 0.65534 of
# deflection) and rounding ties, far beyond them, and NaN (which FEEDBACK cannot encode)
angles = st.one_of(st.floats(-4.0, 4.0), st.sampled_from([0.0, -0.0, 3.27665, -3.27675,
                                                           0.00015, 0.65535, 50.0, -50.0,
                                                           np.nan]))
column = st.lists(angles, min_size=N, max_size=N).map(np.array)
flags = st.lists(st.booleans(), min_size=N, max_size=N).map(lambda v: np.array(v, dtype=bool))
states = st.lists(st.integers(0, 5), min_size=N, max_size=N).map(
    lambda v: np.array(v, dtype=np.int64))


@st.composite
def firmwares(draw):
    """A booted firmware with every array the kernel reads drawn at random, and sensors."""
    fw = ModuleFirmware(SPEC.nodes, ideal_backend(SPEC), lambda arb, data: None)
    fw.boot(0.0, 0.0)
    fw.state[:] = draw(states)
    for name in ("setpoint", "torque_ff", "velocity_ff", "hold"):
        getattr(fw, name)[:] = draw(column)
    fw.last_setpoint[:] = draw(st.lists(st.floats(0.0, 1.0), min_size=N, max_size=N))
    for name in ("safe_watchdog", "limited", "fresh_setpoint"):
        setattr(fw, name, draw(flags)) if name == "limited" else getattr(fw, name).__setitem__(
            slice(None), draw(flags))
    c = fw.config
    c["position_min"][:] = draw(st.sampled_from([-2.6, -0.5, np.nan]))
    c["position_max"][:] = draw(st.sampled_from([2.6, 0.4, np.nan]))
    c["spring_k"][:] = draw(st.lists(st.sampled_from([20.0, 5.0, 0.5]), min_size=N, max_size=N))
    c["watchdog_ms"][:] = draw(st.sampled_from([100.0, 250.0, 1000.0]))
    c["torque_limit"][:] = draw(st.sampled_from([7.0, 0.5]))
    c["safe_mode"][:] = draw(st.lists(st.sampled_from([0.0, 1.0]), min_size=N, max_size=N))
    fw.cycle[:] = draw(st.integers(0, 255))
    output = draw(column)
    if draw(st.booleans()):  # some readings stand still since the last sample
        still = draw(flags)
        fw._enc_output[still] = output[still]
    sensors = Sensors(output_angle=output, motor_angle=draw(column),
                      output_velocity=np.zeros(N), motor_velocity=np.zeros(N),
                      torque_saturated=draw(flags),
                      motor_temperature=np.array(draw(st.lists(
                          st.sampled_from([25.0, 79.9, 80.0, 80.1, np.nan]), min_size=N,
                          max_size=N))),
                      board_temperature=np.zeros(N), current=np.zeros(N), voltage=np.zeros(N))
    now = draw(st.sampled_from([0.05, 0.1, 0.25, 0.3, 1.2]))
    return fw, sensors, now


def _arrays(fw) -> dict:
    keep = ("state", "setpoint", "limited", "hold", "fresh_setpoint", "safe_watchdog", "fault",
            "_enc_output", "last_setpoint")
    out = {k: getattr(fw, k).tobytes() for k in keep}
    out.update({f"config.{k}": v.tobytes() for k, v in fw.config.items()})
    return out


def _numpy(fw) -> ModuleFirmware:
    ref = copy.deepcopy(fw)
    ref._kernel.on = False
    return ref


@settings(max_examples=150, deadline=None)
@given(firmwares())
def test_supervision_is_quiet_exactly_when_numpy_trips_nothing(case):
    fw, sensors, now = case
    ref = _numpy(fw)
    before = _arrays(fw)
    quiet = fw._kernel.quiet(sensors, now)
    tripped = ref.check(now, now, sensors)
    assert quiet == (not tripped)
    if quiet:  # the same as numpy's check(): only the kept output reading changed
        assert _arrays(fw) == _arrays(ref)
        assert fw._enc_output.tobytes() == sensors.output_angle.tobytes()
    else:
        assert _arrays(fw) == before


@settings(max_examples=150, deadline=None)
@given(firmwares())
def test_feedback_payloads_are_numpys_bits_or_left_to_numpy(case):
    fw, sensors, _ = case
    payload = fw._kernel.feedback(sensors)
    try:
        expected = fw._feedback_payload(sensors)
    except ValueError:  # a NaN: FEEDBACK has no encoding for it, the kernel leaves it
        assert payload is None
        return
    assert payload is not None and payload == expected


def test_a_state_out_of_range_is_left_to_numpy():
    fw = ModuleFirmware(SPEC.nodes, ideal_backend(SPEC), lambda arb, data: None)
    fw.boot(0.0, 0.0)
    fw.state[3] = 9
    sensors = fw.sense()
    assert fw._kernel.feedback(sensors) is None
    with pytest.raises(IndexError):
        fw._feedback_payload(sensors)


@settings(max_examples=150, deadline=None)
@given(firmwares())
def test_servo_commands_are_numpys_bits(case):
    fw, _, _ = case
    got, expected = fw._kernel.apply(), fw._servo_commands()
    for a, b in zip(got, expected):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()


TRIPS = {  # what makes modules leave the common case: (the simulator's options, registers)
    "bus-off and reboot": ({"faults": [Fault("busoff", nodes=(4,), start=0.6, end=0.9),
                                       Fault("reboot", nodes=(7,), start=0.7)]}, {}),
}


@pytest.mark.parametrize("world,trip", [("pegs:1", "bus-off and reboot"),
                                        ("rocks:1", "bus-off and reboot")])
def test_whole_runs_send_the_same_frames_compiled_or_not(world, trip, monkeypatch,
                                                        module_frames):
    """A second of the daemon's embedded simulator in which modules trip (the numpy path
    inside a compiled run): every frame the modules send is the same, but the heartbeats,
    which the modules time on the wall clock."""
    from controller.registry import build
    from tools.daemon.embedded import Embedded
    from tools.daemon.session import Session, run_session
    options, registers = TRIPS[trip]

    def frames(compiled: bool) -> tuple[list, str]:
        monkeypatch.setattr(firmware_kernel, "available", lambda: compiled)
        seen = module_frames()
        try:
            ended = repr(run_session(Session(build("three-windows"), duration=1.0, ramp=0.5,
                                             sim=Embedded(world, **options),
                                             registers=registers))["loop"]["reason"])
        except Exception as exc:  # a run the trip stops may end in an error: the same one
            ended = repr(exc)
        return seen, ended
    (compiled, ended), (plain, plain_ended) = frames(True), frames(False)
    assert len(compiled) > 100 and compiled == plain and ended == plain_ended


def test_a_watchdog_trip_sends_the_same_frames_compiled_or_not(monkeypatch):
    """Setpoints, then SYNCs without them until every module's watchdog trips it to SAFE
    (the numpy supervision, inside a compiled run, with its FAULT frames)."""
    from sea_modules import ModuleGroup
    from sea_modules.protocol import FAULT, HEARTBEAT
    from sim.bus.inprocess import pair
    from sim.physics.planar import PlanarBackend, random_board
    from sim.bus.server import SimulatedModules

    def frames(compiled: bool) -> list:
        monkeypatch.setattr(firmware_kernel, "available", lambda: compiled)
        seen: list = []
        host, _ = pair(lambda end: SimulatedModules(end, "snake18", overlap=False,
                                                    backend=PlanarBackend(random_board(1))))
        host.taps.append(lambda msg: seen.append((msg.arbitration_id, bytes(msg.data)))
                         if not HEARTBEAT.base_id <= msg.arbitration_id <= HEARTBEAT.base_id
                         + 0x7F else None)
        with ModuleGroup(host, range(1, N + 1), feedback_timeout=1.0) as group:
            group.discover(strict=True)
            group.enable()
            for k in range(100):
                group.cycle(0.4 * np.sin(0.1 * k + np.arange(N)))
            for _ in range(100):  # 1 s of SYNCs alone
                group.cycle(None)
        host.shutdown()
        return seen
    compiled, plain = frames(True), frames(False)
    assert compiled == plain
    tripped = {arb for arb, _ in compiled if FAULT.base_id < arb <= FAULT.base_id + 0x7F}  # 0x80: SYNC
    assert len(tripped) == N
