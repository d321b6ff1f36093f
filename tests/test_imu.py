"""Protocol v1.1's IMU, end to end: the readings the frame table declares, the generated DBC
and C header, v1.0 and v1.1 modules on one bus, the schedule a host asks for, the simulated
parts in both engines, their faults, and the daemon's estimate, which reads the bus alone."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from sea_modules import ModuleGroup
from sea_modules.bus import open_bus
from sea_modules.protocol import (
    CYCLE_FRAMES, IMU_ACCEL, IMU_GYRO, READINGS, ConfigStatus, Sensor, register,
)
from sea_modules.driver import ConfigError
from sim.bus.server import SimulatedModules
from sim.module.imu import ImuErrors, ImuModel
from sim.module.signals import Inertial

from across import free_port, wait_for_port

ROOT = Path(__file__).resolve().parents[1]
N = 18


def test_the_table_declares_every_reading_and_the_feedback_has_a_column_of_each(snake):
    """Every per-cycle reading has a name, unit, scale and frame; every frame that carries one
    echoes the cycle; a cycle's feedback has each reading by name, a vector's as (n, 3)."""
    sim, group = snake
    assert [r.name for r in READINGS] == ["position", "deflection", "torque", "status", "gyro",
                                          "gyro_saturated", "accel", "accel_saturated"]
    assert [s.name for s in CYCLE_FRAMES] == ["FEEDBACK", "IMU_GYRO", "IMU_ACCEL"]
    for r in READINGS:
        register(r.divider) if r.optional else None
        assert "cycle" in [f.name for f in r.frame.fields]
    assert {r.name: (r.unit, r.scale) for r in READINGS if r.axes == "module"} == {
        "gyro": ("rad/s", 1e-3), "accel": ("m/s^2", 2.5e-3)}
    group.configure({"imu_divider": 1})
    group.enable()
    fb = group.cycle(np.zeros(N))
    assert set(fb.values) == {r.name for r in READINGS} == set(fb.received)
    assert fb["gyro"].shape == fb["accel"].shape == (N, 3) and fb["position"].shape == (N,)
    assert fb.received["gyro"].all() and fb.received["accel"].all() and fb.all_fresh
    assert fb["accel"][:, 2] == pytest.approx(9.81, abs=1.0)  # lying flat: gravity on z


@pytest.mark.parametrize("module", ["dbc", "doc", "c_header"])
def test_the_dbc_the_docs_and_the_c_header_are_the_frame_tables(module):
    done = subprocess.run([sys.executable, "-m", f"sea_modules.protocol.{module}", "--check"],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr


def test_the_firmwares_c_takes_its_numbers_from_the_generated_header():
    """sim/module/_firmware.c includes the header and writes none of the protocol's numbers
    itself: no state, status bit or FEEDBACK offset of its own (the header's --check holds
    the header to the table)."""
    c = (ROOT / "sim" / "module" / "_firmware.c").read_text()
    header = (ROOT / "sea_modules" / "sea_protocol.h").read_text()
    assert '#include "sea_protocol.h"' in c
    for copy in ("enum { BOOT", "ST_ENABLED", "p[6]", "p[7]", "p + 2", "32767"):
        assert copy not in c, copy
    assert "#define SEA_FEEDBACK_TORQUE_OFFSET 4" in header
    assert "#define SEA_IMU_GYRO_GYRO_Z_SCALE 0.001" in header


def test_cantools_decodes_the_imu_frames_from_the_shipped_dbc():
    db = cantools.database.load_file(str(ROOT / "sea_modules" / "sea_modules.dbc"))
    gyro = IMU_GYRO.encode(gyro_x=0.25, gyro_y=-1.5, gyro_z=3.0, saturated=0, cycle=9)
    accel = IMU_ACCEL.encode(accel_x=-0.5, accel_y=0.0, accel_z=9.81, saturated=4, cycle=9)
    assert db.decode_message(IMU_GYRO.frame_id(7), gyro) == {
        "gyro_x": 0.25, "gyro_y": -1.5, "gyro_z": 3.0, "saturated": 0, "cycle": 9}
    got = db.decode_message(IMU_ACCEL.frame_id(18), accel)
    assert got["accel_z"] == pytest.approx(9.81) and got["saturated"] == 4
    assert db.get_message_by_frame_id(0x301).name == "IMU_GYRO_1"
    assert db.get_message_by_frame_id(0x392).name == "IMU_ACCEL_18"


def _mixed(channel, **kw):
    bus = open_bus(channel)
    sim = SimulatedModules(bus, "snake18", v1_nodes=[3], imu_less=[5], **kw).start()
    group = ModuleGroup(channel, range(1, N + 1), feedback_timeout=0.2)
    group.discover(strict=True)
    group.wait_booted()
    return bus, sim, group


def test_a_v1_1_host_runs_v1_0_modules_and_modules_without_an_imu_and_names_them(channel):
    bus, sim, group = _mixed(channel)
    try:
        caps = group.capabilities()
        assert {n: c.lacks() for n, c in caps.items() if c.lacks()} == {
            3: "protocol v1.0", 5: "none fitted"}
        assert caps[1].minor == 1 and caps[1].sensors == Sensor.IMU and caps[3].minor == 0
        with pytest.raises(ConfigError) as unknown:
            group.write(3, "imu_divider", 1)
        assert unknown.value.status == ConfigStatus.UNKNOWN_REGISTER
        with pytest.raises(ConfigError) as refused:
            group.write(5, "imu_divider", 1)
        assert refused.value.status == ConfigStatus.OUT_OF_RANGE
        imu = [n for n, c in caps.items() if c.imu]
        group.configure({"imu_divider": 1}, imu)
        group.enable()
        for _ in range(20):
            fb = group.cycle(np.zeros(N))
        have = fb.received["gyro"] & fb.received["accel"]
        assert have.tolist() == [n not in (3, 5) for n in range(1, N + 1)] and fb.all_fresh
        assert group.counters().missing_imu.sum() == 0  # none was due from 3 and 5
    finally:
        group.close(), sim.stop(), bus.shutdown()


def test_a_host_that_asks_for_no_imu_frames_gets_none(channel):
    """What a v1.0 host does (it never writes imu_divider): v1.1 modules send it nothing new,
    so it sees no frame it does not know."""
    bus = open_bus(channel)
    listener = open_bus(channel)
    sim = SimulatedModules(bus, "snake18").start()
    try:
        with ModuleGroup(channel, range(1, N + 1), feedback_timeout=0.2) as group:
            group.discover(strict=True)
            group.enable()
            for _ in range(20):
                group.cycle(np.zeros(N))
            assert group.counters().invalid_frames == 0
        ids = []
        while (msg := listener.recv(timeout=0.05)) is not None:
            ids.append(msg.arbitration_id >> 7)
        assert len(ids) > 20 * N and not {6, 7} & set(ids)
    finally:
        sim.stop(), listener.shutdown(), bus.shutdown()


def test_the_divider_schedules_the_imu_frames_and_the_host_waits_for_those_due(snake):
    sim, group = snake
    group.configure({"imu_divider": 2})
    group.enable()
    due, got = [], []
    for _ in range(12):
        fb = group.cycle(np.zeros(N))
        due.append(bool(fb.expected["gyro"].all()))
        got.append(bool(fb.received["gyro"].all() and fb.received["accel"].all()))
    assert due == got and due == [c % 2 == 0 for c in range(1, 13)]  # the wire cycle's parity
    assert group.counters().missing_imu.sum() == 0


def test_a_dead_imu_is_not_waited_for_and_is_counted():
    """Node 4's part dies at 0.5 s: its frames are counted missing for a few cycles, then no
    longer waited for (a realtime cycle would otherwise wait out its deadline every time)."""
    from sim.bus.inprocess import pair
    from sim.module.faults import parse_fault
    from sim.world.robots import SNAKE18
    bus, sim = pair(lambda end: SimulatedModules(end, SNAKE18, faults=[
        parse_fault("imudead:4@0.5")]))
    with ModuleGroup(bus, range(1, N + 1), feedback_timeout=0.5) as group:
        group.discover(strict=True)
        group.configure({"imu_divider": 1})
        group.enable()
        for _ in range(100):
            fb = group.cycle(np.zeros(N))
        missing = group.counters().missing_imu
    bus.shutdown()
    assert not fb.received["gyro"][3] and fb.received["gyro"].sum() == N - 1
    assert missing[3] == 5 and missing.sum() == 5  # Cycling.IMU_LOST_AFTER, then not due


def test_the_imu_noise_is_the_datasheets_and_seeded():
    """White noise of the MPU-6000's density at a 100 Hz sample (0.005 deg/s/sqrt(Hz): 0.05
    deg/s), a turn-on bias within +-20 deg/s, the same draws from the same seed."""
    truth = Inertial.at_rest(2000)
    every = np.ones(2000, dtype=bool)
    model = ImuModel(2000, seed=5)
    first, _ = model.sample(truth, every, 0.01)
    second, accel = model.sample(truth, every, 0.02)
    white = (second - first)[:, 2] / math.sqrt(2)  # the bias cancels, all but its walk
    assert white.std() == pytest.approx(math.radians(0.05), rel=0.05)
    assert np.abs(model.gyro_bias).max() <= math.radians(20.0) + 1e-6
    assert np.abs(model.gyro_bias).max() > math.radians(19.0)  # uniform over the range
    assert np.abs(accel[:, 2] - 9.81).max() < 0.08 * 9.81 + 0.2
    again = ImuModel(2000, seed=5)
    assert np.array_equal(again.sample(truth, every, 0.01)[0], first)
    perfect = ImuModel(3, ImuErrors.perfect()).sample(Inertial.at_rest(3), np.ones(3, bool), 0.01)
    assert np.array_equal(perfect[1], Inertial.at_rest(3).specific_force)


def test_the_planar_imu_reads_each_links_turn_and_gravity():
    """Over a period the planar world's gyro is the mean yaw rate of the module's link (its
    turn over the period); lying still, the accelerometer reads g up."""
    from sim.physics.planar import PlanarBackend, free
    from sim.module.signals import POSITION
    from sim.world.robots import SNAKE18
    be = PlanarBackend(free(), SNAKE18)
    assert be.inertial().specific_force == pytest.approx(np.tile([0, 0, 9.81], (N, 1)))
    for k in range(30):
        before = be.world.link_angles()[be._link_of_module]
        target = 0.6 * np.sin(0.3 * k + np.arange(N))
        be.command(np.full(N, POSITION), target, np.zeros(N), np.full(N, 6.0), np.full(N, 7.0))
        be.step(0.01)
        turn = (be.world.link_angles()[be._link_of_module] - before) / 0.01
        imu = be.inertial()
        assert imu.gyro[:, 2] == pytest.approx(turn, rel=1e-9, abs=1e-12)  # the clock's rounding
        assert not imu.gyro[:, :2].any()
    assert np.abs(imu.gyro[:, 2]).max() > 0.1  # the body did move


def test_mujocos_imus_average_their_sensors_over_the_period():
    """MuJoCo's gyro and accelerometer on each module's site, averaged over the period's
    physics steps: at rest on the floor the accelerometers read g up, and a moving body's
    mean gyro is its frame's turn over the period."""
    from sim.physics.mujoco.backend import MujocoBackend
    from sim.module.signals import POSITION
    from controller.estimation.rotations import log
    be = MujocoBackend()
    for _ in range(50):
        be.step(0.01)
    be.inertial()
    be.step(0.01)
    rest = be.inertial()
    assert rest.specific_force[:, 2] == pytest.approx(9.81, abs=0.05)
    assert np.abs(rest.gyro).max() < 0.05
    worst = 0.0
    for k in range(40):
        before = be.module_rotations()
        target = 0.5 * np.sin(0.4 * k + np.arange(N))
        be.command(np.full(N, POSITION), target, np.zeros(N), np.full(N, 6.0), np.full(N, 7.0))
        be.step(0.01)
        turn = log(np.swapaxes(before, 1, 2) @ be.module_rotations()) / 0.01
        gyro = be.inertial().gyro
        worst = max(worst, float(np.abs(gyro - turn).max() / max(np.abs(turn).max(), 0.1)))
    assert worst < 0.15  # the mean of ten 1 ms samples against the turn's chord


def _control(*argv: str) -> dict:
    from tools.cli import main
    import io
    import contextlib
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["control", *argv, "--json", "--quiet"])
    return code, json.loads(out.getvalue().strip().splitlines()[-1])


def test_the_daemon_says_which_modules_lack_an_imu_and_runs_with_the_others(tmp_path):
    log = tmp_path / "mixed.mcap"
    code, s = _control("--sim", "free", "--duration", "2", "--ramp", "0.5", "--sim-v1", "3",
                       "--sim-no-imu", "5", "--log", str(log))
    assert code == 0 and s["imu"]["lacking"] == {"3": "protocol v1.0", "5": "none fitted"}
    assert s["imu"]["chain"] == "snake18-planar" and len(s["imu"]["modules"]) == N - 2
    from tools.logs.reader import read_messages
    texts = [m["text"] for _, _, m in read_messages(log, {"/events"})]
    assert any("node 3 (protocol v1.0), node 5 (none fitted)" in t for t in texts)
    chassis = [m for _, _, m in read_messages(log, {"/chassis"})]
    assert chassis and {m["modules"] for m in chassis} == {N - 2}


def test_a_dead_and_a_stuck_imu_are_said_and_the_estimate_carries_on(tmp_path):
    log = tmp_path / "faulty.mcap"
    code, s = _control("--sim", "free", "--duration", "4", "--ramp", "0.5", "--log", str(log),
                       "--fault", "imudead:4@2", "--fault", "imustuck:6@3")
    assert code == 0 and s["faults"]["imudead"] > 0 and s["faults"]["imustuck"] > 0
    from tools.logs.reader import read_messages
    events = [m for _, _, m in read_messages(log, {"/events"}) if m["kind"] == "imu"]
    said = [(e.get("node"), e["text"]) for e in events if e.get("node")]
    assert [n for n, _ in said] == [4, 6]
    assert "sends nothing" in said[0][1] and "stuck" in said[1][1]
    last = [m for _, _, m in read_messages(log, {"/chassis"})][-1]
    assert last["modules"] == N - 2 and abs(last["yaw"]) < 0.1


@pytest.mark.parametrize("held", [False, True], ids=["estimate", "held-heading"])
def test_the_estimate_reads_the_bus_alone_and_is_the_same_bit_for_bit(monkeypatch, tmp_path,
                                                                       held):
    """A run on a peg board, twice as usual, then with every ground-truth reading of the
    simulated world raising and the host given no world: the same /imu and /chassis, and
    with a held heading (which steers by the estimate) the same set-points on /joints."""
    from sim.physics.planar import PlanarBackend
    from sim.world.ground_truth import GroundTruth
    from tools.daemon import embedded
    from tools.logs.reader import read_messages

    def estimate(name: str):
        log = tmp_path / f"{name}.mcap"
        code, _ = _control("--sim", "pegs:2", "--controller", "obstacle-aided", "--duration",
                           "3", "--ramp", "0.5", "--log", str(log),
                           *(["--heading", "10"] if held else []))
        assert code == 0
        topics = {"/imu", "/chassis", "/mode"} | ({"/joints"} if held else set())
        return [json.dumps(m.get("setpoint") if topic == "/joints" else m)
                for topic, _, m in read_messages(log, topics)]

    seeing = estimate("seeing")
    assert estimate("again") == seeing

    def unreadable(*args, **kwargs):
        raise AssertionError("the estimate read the simulator's ground truth")

    for name in ("centre_of_mass", "module_positions", "module_rotations", "solid_poses",
                 "external_torque", "spring_torque", "frame", "progress", "displacement"):
        if hasattr(PlanarBackend, name) or hasattr(GroundTruth, name):
            monkeypatch.setattr(PlanarBackend, name, unreadable)
    monkeypatch.setattr(embedded, "_ground_truth", lambda modules: None)
    assert estimate("blind") == seeing


def test_python_cans_logger_opens_the_hub_and_sees_imu_frames(tmp_path):
    """`python -m can.logger -i hub` (our bus, registered with python-can) beside a run
    through the hub: IMU_GYRO and IMU_ACCEL frames from every module in its log."""
    port = free_port()
    url = f"ws://127.0.0.1:{port}/"
    sea = [sys.executable, "-m", "tools.cli"]
    procs = [subprocess.Popen([*sea, "bus", "hub", "--port", str(port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        wait_for_port(port, procs[0], timeout=20.0)
        procs.append(subprocess.Popen([*sea, "sim", "--bus", f"remote:{url}", "--world", "free"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        frames = tmp_path / "frames.log"
        logger = subprocess.Popen([sys.executable, "-m", "can.logger", "-i", "hub", "-c", url,
                                   "-f", str(frames)], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True)
        procs.append(logger)
        done = subprocess.run([*sea, "control", "--bus", f"remote:{url}", "--lockstep",
                               "--duration", "1", "--ramp", "0.2", "--quiet"],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait(timeout=10)
    ids = [int(line.split()[2].split("#")[0], 16) for line in frames.read_text().splitlines()
           if "#" in line]
    assert {i & 0x7F for i in ids if i >> 7 == 6} == set(range(1, N + 1))
    assert {i & 0x7F for i in ids if i >> 7 == 7} == set(range(1, N + 1))




@pytest.mark.skipif(not hasattr(can, "interfaces"), reason="python-can")
def test_the_imu_frames_over_socketcan(channel):
    """The same frames on a SocketCAN bus (vcan0): skipped where the kernel has no AF_CAN."""
    from sea_modules.bus import af_can_available
    if not af_can_available():
        pytest.skip("this kernel has no AF_CAN sockets, so SocketCAN cannot run here (on "
                    "Linux: modprobe vcan; ip link add vcan0 type vcan; ip link set vcan0 up)")
    bus = open_bus("socketcan:vcan0")
    sim = SimulatedModules(bus, "snake18").start()
    try:
        with ModuleGroup("socketcan:vcan0", range(1, N + 1), feedback_timeout=0.2) as group:
            group.discover(strict=True)
            group.configure({"imu_divider": 1})
            group.enable()
            for _ in range(20):
                fb = group.cycle(np.zeros(N))
            assert fb.received["gyro"].all() and fb.received["accel"].all()
    finally:
        sim.stop(), bus.shutdown()
