"""ModuleGroup against 18 simulated modules, in one process over python-can's virtual bus."""

from __future__ import annotations

import math
import threading

import can
import numpy as np
import pytest

from sea_modules.bus import open_bus
from sea_modules import ConfigError, FaultCode, ModuleGroup, State, StateError, Status
from sea_modules.protocol import CONFIG_REQ, CONFIG_RSP, ConfigStatus, register

K = 20.0  # the firmware's default spring constant, N m / rad
N = 18


def wave(t: float, amplitude: float = 0.5) -> np.ndarray:
    return amplitude * min(1.0, t) * np.sin(2 * np.pi * 0.5 * t - np.linspace(0, 3 * np.pi, N))


def drive(group: ModuleGroup, seconds: float, start: float = 0.0, rate: float = 100.0):
    """Command the wave for `seconds`; returns (setpoints, feedback) per cycle."""
    out = []
    for c in range(int(seconds * rate)):
        sp = wave(start + c / rate)
        out.append((sp, group.cycle(sp)))
    return out


def raw_bus(channel: str) -> can.BusABC:
    return can.Bus(interface="virtual", channel=channel.split(":", 1)[1])


def send_raw(bus: can.BusABC, arbitration_id: int, data: bytes) -> None:
    bus.send(can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False))


def test_discovery_reports_missing_and_unexpected(snake, channel):
    _, group = snake
    found = group.discover()
    assert found.ok and sorted(found.found) == list(range(1, 19))
    assert all(hb.state == State.DISABLED and hb.protocol_version == 1
               for hb in found.found.values())
    with ModuleGroup(channel, range(1, 20)) as wider, ModuleGroup(channel, range(1, 18)) as fewer:
        w = wider.discover(0.3)
        assert w.missing == (19,) and not w.ok
        f = fewer.discover(0.3, full=True)
        assert f.unexpected == (18,) and f.missing == ()


def test_sine_is_tracked_with_torque_consistent_with_k(snake):
    sim, group = snake
    group.enable()
    history = drive(group, 3.0)
    assert all(fb.all_fresh for _, fb in history)
    lag = np.array([fb.position - sp for (sp, _), (_, fb) in zip(history[100:], history[101:])])
    assert np.sqrt(np.mean(lag ** 2)) < 0.01  # tracks the previous cycle's setpoint
    assert np.ptp([fb.position[0] for _, fb in history[100:]]) > 0.9  # it really moves
    for _, fb in history:
        # torque = k x deflection, within the fields' quantisation (1e-3 N m, 2e-5 rad)
        assert np.all(np.abs(fb.torque - K * fb.deflection) <= 0.5e-3 + K * 1e-5 + 1e-9)
        assert np.allclose(fb.motor_position, fb.position + fb.deflection)
        assert np.all(fb.has(Status.ENABLED)) and not np.any(fb.has(Status.STALE))
    # a steady load deflects each spring by tau / k, and the modules report the load
    load = np.linspace(-3.0, 3.0, N)
    sim.backend.external_torque[:] = load
    hold = np.zeros(N)
    for _ in range(100):
        fb = group.cycle(hold)
    assert fb.deflection == pytest.approx(-load / K, abs=2e-4)
    assert fb.torque == pytest.approx(-load, abs=5e-3)
    # the motor side holds the setpoint; the output gives way by the spring's deflection
    assert fb.motor_position == pytest.approx(hold, abs=2e-4)


def test_watchdog_expiry_goes_safe_and_says_so(snake):
    _, group = snake
    group.enable()
    drive(group, 1.2)
    assert group.faults() == []
    held = group.cycle(None)  # SYNC with no setpoint: 10 ms of module time each
    positions = [held.position]
    for _ in range(8):
        fb = group.cycle(None)
        positions.append(fb.position)
    assert np.all(fb.has(Status.WATCHDOG)) and not np.any(fb.has(Status.ENABLED))
    assert np.all(fb.has(Status.STALE))
    events = group.faults()
    assert sorted(e.node for e in events) == list(range(1, 19))
    assert all(e.code == FaultCode.WATCHDOG and e.state == State.SAFE and 50 < e.detail <= 70
               for e in events)
    group.wait_for_state(State.SAFE)
    assert group.read(3, "watchdog_trips") == 1
    # damped hold (the default safe mode): the joints stay where the watchdog caught them
    for _ in range(50):
        fb = group.cycle(wave(5.0))
    assert fb.position == pytest.approx(positions[0], abs=0.1)
    with pytest.raises(StateError, match="SAFE"):
        group.enable()  # SAFE needs an explicit disable or clear first
    group.clear()
    group.enable()
    assert np.all(group.cycle(np.zeros(N)).has(Status.ENABLED))


def test_estop_latches_until_clear_and_never_resumes_by_itself(snake):
    _, group = snake
    group.enable()
    drive(group, 1.5)
    group.estop(wait=True)
    frozen = group.cycle(None).position
    assert all(e.code == FaultCode.ESTOP for e in group.faults())
    for attempt in (group.enable, lambda: group.reset(timeout=0.2)):
        with pytest.raises(StateError, match="ESTOP"):
            attempt()
    history = drive(group, 1.0, start=3.0)  # setpoints keep coming: nothing may move
    for _, fb in history:
        assert np.all(fb.has(Status.ESTOP)) and not np.any(fb.has(Status.ENABLED))
    # limp, and nothing pushes: the joints coast to a stop near where e-stop caught them
    assert history[-1][1].position == pytest.approx(frozen, abs=0.05)
    assert group.read(1, "commands_refused") >= 2
    group.clear()
    assert set(group.states.values()) == {State.DISABLED}  # cleared, not moving
    fb = drive(group, 0.5, start=3.0)[-1][1]
    assert fb.position == pytest.approx(frozen, abs=0.05)
    assert not np.any(fb.has(Status.ENABLED) | fb.has(Status.ESTOP))


def test_invalid_frames_are_counted_and_change_nothing(snake, channel):
    _, group = snake
    group.enable()
    fb = drive(group, 1.2)[-1][1]
    sp = fb.position.copy()
    for _ in range(5):
        before = group.cycle(sp)
    invalid = np.array(list(group.read_all("frames_invalid").values()))
    bad = raw_bus(channel)
    try:
        send_raw(bad, 0x100, b"\x10\x27\x10\x27")  # GROUP_POS, 4 bytes: nodes 1-4
        send_raw(bad, 0x080 | 0, b"\x01\x02")  # SYNC with 2 bytes: everyone
        send_raw(bad, 0x400 | 5, bytes(8))  # function 8 is not in protocol v1.1: node 5
        send_raw(bad, 0x000, bytes([9, 7]))  # NMT command 9 for node 7
        send_raw(bad, 0x200 | 8, (2 ** 31 - 1).to_bytes(4, "little") + bytes(4))  # 2147 rad
        send_raw(bad, 0x600 | 9, bytes([7, 0x10, 0, 0, 0, 0, 0, 0]))  # CONFIG op 7
        send_raw(bad, 0x181, bytes(3))  # a short "FEEDBACK" seen by the host
        for _ in range(20):
            after = group.cycle(sp)
    finally:
        bad.shutdown()
    expected = np.zeros(N, dtype=int)
    expected[[0, 1, 2, 3]] += 1
    expected += 1
    expected[[4, 6, 7, 8]] += 1
    counts = np.array(list(group.read_all("frames_invalid").values()))
    assert (counts - invalid).tolist() == expected.tolist()
    assert after.position == pytest.approx(before.position, abs=2e-3)  # nobody moved
    assert set(group.states.values()) == {State.ENABLED}
    assert group.counters().invalid_frames >= 1


def test_configuration_reads_back_and_refusals_are_clear(snake, channel):
    _, group = snake
    written = group.configure({"spring_k": 25.0, "watchdog_ms": 80,
                               "position_max": np.linspace(1.0, 1.5, N)})
    assert written[18] == {"spring_k": 25.0, "watchdog_ms": 80, "position_max": 1.5}
    assert group.read(7, "spring_k") == 25.0
    with pytest.raises(ValueError, match="watchdog_ms"):
        group.configure({"watchdog_ms": 1})  # below the register's range: caught here
    with pytest.raises(ConfigError, match="read-only"):
        group.write(1, "serial_number", 3)
    # a module refuses an out-of-range value that a careless host sends anyway
    reg = register("watchdog_ms")
    rsp = group._transact([(2, 2, reg, 1)], None)[0]
    assert rsp["status"] == ConfigStatus.OUT_OF_RANGE and rsp["watchdog_ms"] == 80
    # unknown register
    bad = raw_bus(channel)
    try:
        listener = raw_bus(channel)
        send_raw(bad, CONFIG_REQ.frame_id(4), bytes([1, 0x99, 0x09, 0, 0, 0, 0, 0]))
        msg = listener.recv(1.0)
        while msg.arbitration_id != CONFIG_RSP.frame_id(4):
            msg = listener.recv(1.0)
        assert CONFIG_RSP.decode(bytes(msg.data))["status"] == ConfigStatus.UNKNOWN_REGISTER
        listener.shutdown()
    finally:
        bad.shutdown()
    group.enable()
    with pytest.raises(ConfigError, match="WRONG_STATE"):
        group.write(5, "spring_k", 30.0)
    assert group.read(5, "spring_k") == 25.0
    # the torque the modules report follows the configured constant
    group.cycle(np.zeros(N))
    fb = drive(group, 0.5)[-1][1]
    assert np.all(np.abs(fb.torque - 25.0 * fb.deflection) <= 1e-3)


def test_reset_restores_power_on_configuration(snake):
    _, group = snake
    group.write(3, "spring_k", 40.0)
    group.reset([3])
    assert group.heartbeats()[3].state == State.DISABLED
    assert group.read(3, "spring_k") == K
    assert group.read(4, "spring_k") == K


def test_a_silent_module_is_marked_missing(channel):
    from sim.bus.server import SimulatedModules

    with open_bus(channel) as bus, SimulatedModules(bus, "snake18"):
        with ModuleGroup(channel, range(1, 20), feedback_timeout=0.25) as group:
            group.discover()
            group.enable(range(1, 19))
            for _ in range(3):
                fb = group.cycle(np.zeros(19))
            assert fb.fresh.tolist() == [True] * 18 + [False]
            c = group.counters()
            assert c.consecutive_missing.tolist() == [0] * 18 + [3]
            assert c.missing_feedback[18] == 3
            # feedback handed out is never overwritten by later cycles
            kept, snapshot = fb, fb.position.copy()
            for _ in range(6):
                group.cycle(np.full(19, 0.4))
            assert np.array_equal(kept.position, snapshot)
            assert group.cycle(np.full(19, 0.4)).position[0] > 0.2  # and it did move on


def test_telemetry_pages_carry_the_motor_angle(snake):
    _, group = snake
    group.configure({"telemetry_divider": 1})
    group.enable()
    drive(group, 1.0)
    for _ in range(40):  # hold still: the four pages rotate, one per SYNC
        fb = group.cycle(wave(1.0))
    t = group.telemetry(6)
    assert t["motor_angle"] == pytest.approx(fb.motor_position[5], abs=2e-3)
    assert {"output_velocity", "motor_temperature", "voltage"} <= set(t)


def test_one_receive_path_loses_nothing_under_concurrent_use(snake):
    """Configuration reads from another thread while the control loop runs."""
    _, group = snake
    group.enable()
    reads, errors = [], []

    def reader():
        try:
            for _ in range(30):
                reads.append(group.read_all("frames_received"))
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    t = threading.Thread(target=reader)
    t.start()
    history = drive(group, 2.0)
    t.join(10)
    assert not errors and len(reads) == 30 and all(len(r) == N for r in reads)
    assert all(fb.all_fresh for _, fb in history)
    c = group.counters()
    assert c.stale_feedback == 0 and c.duplicate_feedback == 0 and c.missing_feedback.sum() == 0


def test_bad_arguments_fail_clearly(snake):
    _, group = snake
    with pytest.raises(ValueError, match=r"shape \(18,\)"):
        group.cycle(np.zeros(5))
    with pytest.raises(ValueError, match="not in this group"):
        group.enable([40])
    with pytest.raises(KeyError, match="unknown register 'spring'"):
        group.read(1, "spring")
    with pytest.raises(ValueError, match="distinct"):
        ModuleGroup(group.bus, [1, 1])
    assert math.isnan(np.nan)  # NaN setpoints mean keep, never an error:
    group.enable()
    fb = group.cycle(np.full(N, np.nan))
    assert fb.all_fresh and np.all(fb.has(Status.STALE))


def test_discovery_returns_on_boot_up_and_wait_booted_sees_the_module_through(channel):
    """A module's first heartbeat (the boot-up frame) says BOOT, and the next one, at its own
    pace, DISABLED. Discovery returns on the first; the daemon's setup waits for the second
    before it checks that the module is DISABLED (the start-up race of the restructuring
    issue), and a module that never leaves BOOT is named."""
    from sea_modules.bus import open_bus
    from sea_modules.protocol import HEARTBEAT, PROTOCOL_VERSION
    from tools.daemon.session import _setup

    def heartbeat(state: State) -> can.Message:
        return can.Message(arbitration_id=HEARTBEAT.frame_id(1), is_extended_id=False,
                           data=HEARTBEAT.encode(state=int(state), fault=0, uptime_ms=0,
                                                 protocol_version=PROTOCOL_VERSION))

    def power_on(module, *states):
        timers = [threading.Timer(0.03 + 0.15 * i, module.send, [heartbeat(st)])
                  for i, st in enumerate(states)]
        for t in timers:
            t.start()
        return timers

    with open_bus(channel) as module, ModuleGroup(channel, [1]) as group:
        timers = power_on(module, State.BOOT, State.DISABLED)
        assert group.discover(strict=True).ok
        assert group.states == {1: State.BOOT}  # what the daemon used to read at once
        group.wait_booted()
        assert group.states == {1: State.DISABLED}
        for t in timers:
            t.join()
    with open_bus(channel) as module, ModuleGroup(channel, [1]) as group:
        timers = power_on(module, State.BOOT)  # and nothing after it
        with pytest.raises(StateError, match="1: BOOT"):
            _setup(group, {})
        for t in timers:
            t.join()


def test_group_setpoints_latch_only_for_enabled_modules_and_keep_means_keep():
    """GROUP_POS, decoded for its four slots at once: an ENABLED module takes its setpoint
    (fresh, for the watchdog), KEEP leaves the previous one, a DISABLED module takes none, and
    a module that did not hear the frame is not touched."""
    from sea_modules.protocol import GROUP_POS
    from sim.physics.backend import ideal_backend
    from sim.module.firmware import ModuleFirmware
    from sim.world.robots import SNAKE18
    sent = []
    fw = ModuleFirmware(range(1, 19), ideal_backend(SNAKE18), lambda fid, data: sent.append(fid))
    fw.boot(0.0, 0.0)
    fw.state[[0, 1, 2]] = int(State.ENABLED)  # nodes 1..3; node 4 stays DISABLED
    fw.setpoint[:] = 0.5
    keep = GROUP_POS.fields[0].keep
    data = np.array([1000, keep, -2000, 3000], dtype="<i2").tobytes()  # nodes 1..4, 1e-4 rad
    heard = np.ones(18, dtype=bool)
    heard[2] = False  # node 3 missed it
    fw.handle(GROUP_POS.frame_id(0), data, 1.0, 1.0, hear=heard)
    assert fw.setpoint[:4].tolist() == [0.1, 0.5, 0.5, 0.5]
    assert fw.fresh_setpoint[:4].tolist() == [True, False, False, False]
    assert fw.last_setpoint[0] == 1.0 and fw.last_setpoint[1] == 0.0
    assert fw.frames_received[:4].tolist() == [1, 1, 0, 1]  # heard, KEEP or not, counts


def test_an_in_process_cycle_takes_its_feedback_in_the_callers_thread():
    """On a lockstep bus the driver takes a SYNC's answers itself, right after sending it, as
    one batch: no FEEDBACK frame waits for the receiver thread to be woken."""
    import threading

    from sim.bus.inprocess import pair
    from sim.bus.server import SimulatedModules
    host, _ = pair(lambda end: SimulatedModules(end, "snake18", mode="lockstep"))
    where: list[str] = []
    with ModuleGroup(host, range(1, 19)) as group:
        group.discover(strict=True)
        group.enable()
        on_reading = group._on_reading  # where every FEEDBACK frame of ours ends up

        def spy(slot, i, data, now):
            where.append(threading.current_thread().name)
            on_reading(slot, i, data, now)
        group._on_reading = spy
        for _ in range(50):
            assert group.cycle(np.zeros(18)).all_fresh
    host.shutdown()
    assert len(where) == 50 * 18 and set(where) == {threading.main_thread().name}


def test_a_renumbered_module_takes_the_setpoint_of_its_new_group_slot():
    """After ID_ASSIGN moves node 3 to node 20, GROUP_POS group 4 slot 3 (node 20) is its
    setpoint, and group 0 slot 2 (node 3) no longer is anyone's."""
    from sea_modules.protocol import GROUP_POS, ID_ASSIGN
    from sim.world.robots import SNAKE18
    from sim.physics.backend import ideal_backend
    from sim.module.firmware import ModuleFirmware
    fw = ModuleFirmware(range(1, 19), ideal_backend(SNAKE18), lambda fid, data: None)
    fw.boot(0.0, 0.0)
    keep = GROUP_POS.fields[0].keep

    def group(g: int, slot: int, raw: int) -> None:
        words = [keep] * 4
        words[slot] = raw
        fw.handle(GROUP_POS.frame_id(g), np.array(words, dtype="<i2").tobytes(), 1.0, 1.0)
    group(0, 2, 1000)  # fills the cache of group 0 while node 3 is in it
    fw.handle(ID_ASSIGN.frame_id(0), ID_ASSIGN.encode(serial=int(fw.serial[2]), node=20), 1, 1)
    assert int(fw.nodes[2]) == 20
    fw.state[2] = int(State.ENABLED)
    group(0, 2, 2000)  # node 3: nobody now
    assert fw.setpoint[2] == 0.0
    group(4, 3, 3000)  # node 20
    assert fw.setpoint[2] == pytest.approx(0.3)


def test_heartbeats_due_together_are_the_frames_each_module_would_send():
    """`tick` encodes the heartbeats that fall due together in one numpy pass: the same frames,
    in the same order, as one HEARTBEAT.encode per module; a state HEARTBEAT cannot carry is
    still an error, not a wrong byte."""
    from sim.world.robots import SNAKE18
    from sim.physics.backend import ideal_backend
    from sim.module.firmware import ModuleFirmware
    rng = np.random.default_rng(5)
    for trial in range(20):
        batch, single = [], []
        fw = ModuleFirmware(range(1, 19), ideal_backend(SNAKE18),
                            lambda fid, data: batch.append((fid, bytes(data))))
        fw.boot(0.0, 0.0)
        batch.clear()  # the boot-up frames
        fw.state[:] = rng.integers(0, len(State), 18)
        fw.fault[:] = rng.choice([int(c) for c in FaultCode], 18)
        fw.boot_time[:] = rng.uniform(-5.0, 3000.0, 18)  # uptime 0 (booted later) to ~2^32 ms
        due = np.flatnonzero(rng.random(18) < 0.7)
        now = float(rng.uniform(0.0, 4.3e6))
        fw._heartbeats(due, now)
        fw.send = lambda fid, data: single.append((fid, bytes(data)))
        for i in due:
            fw._heartbeat(int(i), now)
        assert batch == single and len(batch) == len(due)
    fw.state[3] = 99
    with pytest.raises(ValueError, match="state"):
        fw._heartbeats(np.arange(18), 1.0)


def test_a_stuck_encoder_beside_an_infinite_motor_reading_trips_with_a_saturated_detail():
    """FAULT's detail is a u32: a deflection beyond it (here an infinite motor angle) saturates
    there, where it used to raise OverflowError out of the firmware's SYNC."""
    import dataclasses
    from sea_modules.protocol import FAULT
    from sim.world.robots import SNAKE18
    from sim.physics.backend import ideal_backend
    from sim.module.firmware import ModuleFirmware
    sent = []
    fw = ModuleFirmware(range(1, 19), ideal_backend(SNAKE18),
                        lambda fid, data: sent.append((fid, bytes(data))))
    fw.boot(0.0, 0.0)
    fw.state[:] = int(State.ENABLED)
    fw.last_setpoint[:] = 1.0
    sensors = fw.sense()
    fw.check(1.0, 1.0, sensors)  # the first sample: the encoders' last reading
    motor = sensors.motor_angle.copy()
    motor[4], motor[7] = np.inf, 10_000.0  # 1e10 urad: beyond the u32 too
    sent.clear()
    assert fw.check(1.001, 1.001, dataclasses.replace(sensors, motor_angle=motor))
    faults = {fid & 0x7F: FAULT.decode(data) for fid, data in sent if fid >> 7 == FAULT.function}
    assert sorted(faults) == [5, 8]
    assert all(f["code"] == int(FaultCode.ENCODER) and f["detail"] == 0xFFFFFFFF
               for f in faults.values())
    assert fw.state[4] == fw.state[7] == int(State.FAULT) and fw.state[0] == int(State.ENABLED)


def test_modules_served_already_are_not_started_again(snake):
    """A second start() would put a second thread on the bus's reads (a `with` around
    `SimulatedModules(...).start()` did: CI caught its thread reading a websocket that the
    bus's shutdown was closing). It is refused, and the modules serve on."""
    sim, group = snake
    with pytest.raises(RuntimeError, match="served already"):
        sim.start()
    with pytest.raises(RuntimeError, match="served already"):
        with sim:
            pass
    assert group.discover(timeout=1.0).ok
