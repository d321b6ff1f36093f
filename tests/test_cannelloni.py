"""cannelloni's TCP stream (sea_modules.cannelloni): the wire format against its
specification's bytes, the two buses over real loopback sockets, the driver and the simulated
modules across them, and `sea sim` + `sea control` as two processes in realtime."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
import time

import can
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from sea_modules import BusUnavailable, DriverError, ModuleGroup, open_bus, parse_bus_spec
from sea_modules.cannelloni import CannelloniClient, CannelloniServer, PeerClosed
from sea_modules.cannelloni.wire import WireError, decode, encode
from sim.bus.server import SimulatedModules
from tools.cli import main
from tools.logs.reader import read_messages

from across import realtime_across


def msg(ident: int, data: bytes = b"", **kw) -> can.Message:
    return can.Message(arbitration_id=ident, data=data, is_extended_id=kw.pop("ext", False), **kw)


# ---------------------------------------------------------------------------- the wire format
def test_frames_are_encoded_as_the_specification_lays_them_out():
    """doc/tcp_protocol.md: can_id u32 big-endian with <linux/can.h>'s flags, len u8, data;
    CAN FD sets len's top bit and adds a flags byte; a remote frame has no data section."""
    assert encode(msg(0x123, b"\x01\x02")) == bytes.fromhex("00000123" "02" "0102")
    assert encode(msg(0x1ABCDEF, b"\xff", ext=True)) == bytes.fromhex("81abcdef" "01" "ff")
    assert encode(msg(0x7FF, is_remote_frame=True, dlc=3)) == bytes.fromhex("400007ff" "03")
    assert encode(msg(0x001, b"", is_error_frame=True)) == bytes.fromhex("20000001" "00")
    fd = msg(0x10, bytes(range(12)), is_fd=True, bitrate_switch=True, error_state_indicator=True)
    assert encode(fd) == bytes.fromhex("00000010" "8c" "03") + bytes(range(12))


@pytest.mark.parametrize("bad, why", [
    (msg(0x800, b""), "11 bits"),
    (msg(0x20000000, b"", ext=True), "29 bits"),
    (msg(0x10, bytes(9), check=False), "at most 8"),
    (msg(0x10, bytes(9), is_fd=True, check=False), "CAN FD payload"),
])
def test_a_frame_the_format_cannot_carry_is_refused(bad, why):
    with pytest.raises(ValueError, match=why):
        encode(bad)


frames = st.one_of(
    st.builds(lambda i, d, ext, err: msg(i & (0x1FFFFFFF if ext else 0x7FF), d, ext=ext,
                                         is_error_frame=err),
              st.integers(0, 0x1FFFFFFF), st.binary(max_size=8), st.booleans(), st.booleans()),
    st.builds(lambda i, n: msg(i, is_remote_frame=True, dlc=n), st.integers(0, 0x7FF),
              st.integers(0, 8)),
    st.builds(lambda i, n, brs, esi: msg(i, bytes(range(n)), is_fd=True, bitrate_switch=brs,
                                         error_state_indicator=esi),
              st.integers(0, 0x7FF), st.sampled_from([0, 5, 8, 12, 24, 48, 64]), st.booleans(),
              st.booleans()),
)


@settings(max_examples=200, deadline=None)
@given(st.lists(frames, max_size=12))
def test_a_stream_decodes_to_the_frames_it_was_encoded_from_wherever_it_is_cut(sent):
    stream = b"".join(encode(m) for m in sent)
    got, used = decode(stream, timestamp=5.0)
    assert used == len(stream) and len(got) == len(sent)
    for a, b in zip(sent, got):
        assert a.equals(b, timestamp_delta=None), (a, b)
        assert b.timestamp == 5.0
    ends = np.cumsum([len(encode(m)) for m in sent]).tolist()
    for cut in range(len(stream)):  # a partial frame waits for its bytes
        part, used = decode(stream[:cut])
        whole = sum(1 for e in ends if e <= cut)
        assert len(part) == whole and used == (ends[whole - 1] if whole else 0)


@pytest.mark.parametrize("stream, why", [
    (bytes.fromhex("00000123" "09") + bytes(9), "at most 8"),
    (bytes.fromhex("00000123" "8d" "00") + bytes(13), "not a CAN FD length"),
    (bytes.fromhex("40000123" "88" "00") + bytes(8), "remote"),
])
def test_a_length_out_of_range_is_an_error_not_a_guess(stream, why):
    with pytest.raises(WireError, match=why):
        decode(stream)


# ---------------------------------------------------------------------------- the buses
@pytest.fixture
def server():
    bus = CannelloniServer("127.0.0.1:0")
    yield bus
    bus.shutdown()


def pump(server: CannelloniServer, until, timeout: float = 3.0) -> list[can.Message]:
    """Read the server until `until(frames so far)`; (the server reads in the caller's thread,
    which is also where it takes new clients)."""
    got, end = [], time.monotonic() + timeout
    while not until(got) and time.monotonic() < end:
        m = server.recv(0.05)
        if m is not None:
            got.append(m)
    return got


def connect(server: CannelloniServer) -> CannelloniClient:
    box = {}
    t = threading.Thread(target=lambda: box.setdefault("c", CannelloniClient(
        f"127.0.0.1:{server.port}")))
    t.start()
    pump(server, lambda _: not t.is_alive(), 3.0)  # the banner is read once accepted
    t.join()
    return box["c"]


def test_frames_go_both_ways_and_every_client_hears_the_others(server):
    a, b = connect(server), connect(server)
    try:
        assert server.clients == 2
        a.send(msg(0x10, b"\x01"))
        a.send_all([msg(0x11, b"\x02\x03"), msg(0x1234567, b"", ext=True)])
        got = pump(server, lambda g: len(g) == 3)
        assert [(m.arbitration_id, bytes(m.data)) for m in got] == \
            [(0x10, b"\x01"), (0x11, b"\x02\x03"), (0x1234567, b"")]
        assert got[2].is_extended_id and not got[0].is_extended_id
        heard = [b.recv(1.0) for _ in range(3)]  # b hears a, as on a bus; a hears itself not
        assert [m.arbitration_id for m in heard] == [0x10, 0x11, 0x1234567]
        server.send_all([msg(0x20 + i, bytes([i] * 8)) for i in range(18)])
        for client in (a, b):
            back = [client.recv(1.0) for _ in range(18)]
            assert [bytes(m.data) for m in back] == [bytes([i] * 8) for i in range(18)]
            assert abs(back[0].timestamp - time.time()) < 5  # arrival time, time.time()
        assert a.recv(0.05) is None
    finally:
        a.shutdown()
        b.shutdown()


def test_a_client_that_is_not_cannelloni_is_dropped_and_the_others_go_on(server):
    good = connect(server)
    try:
        stranger = socket.create_connection(("127.0.0.1", server.port))
        stranger.sendall(b"GET / HTTP/1.1\r\n\r\n")
        good.send(msg(0x42, b"ok"))
        got = pump(server, lambda g: len(g) == 1 and any("banner" in d for d in server.dropped))
        assert [m.arbitration_id for m in got] == [0x42]
        assert any("did not open with cannelloni's banner" in d for d in server.dropped)
        stranger.close()
        good.send(msg(0x43))
        assert [m.arbitration_id for m in pump(server, lambda g: len(g) == 1)] == [0x43]
    finally:
        good.shutdown()


def test_a_client_that_leaves_is_forgotten_and_frames_nobody_hears_are_counted(server):
    c = connect(server)
    c.shutdown()
    pump(server, lambda _: server.clients == 0)
    assert server.clients == 0 and "closed the connection" in server.dropped[-1]
    server.send(msg(0x10))
    assert server.frames_unheard == 1


def test_the_client_says_when_the_server_goes_away(server):
    c = connect(server)
    try:
        server.shutdown()
        with pytest.raises(PeerClosed, match="closed the connection"):
            c.recv(2.0)
    finally:
        c.shutdown()


def listener(answer: bytes | None):
    """A TCP server on loopback that answers a connection with `answer` (None: silence)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def serve():
        conn, _ = srv.accept()
        if answer is not None:
            conn.sendall(answer)
        time.sleep(1.5)
        conn.close()
    threading.Thread(target=serve, daemon=True).start()
    return srv


@pytest.mark.parametrize("answer, why", [
    (b"SSH-2.0-OpenSSH_9.2\r\n", "did not open with cannelloni's banner"),
    (None, "sent no cannelloni banner within 0.3 s"),
])
def test_a_server_that_is_not_cannelloni_is_a_clear_error(answer, why):
    srv = listener(answer)
    try:
        with pytest.raises(can.CanInitializationError, match=why):
            CannelloniClient(f"127.0.0.1:{srv.getsockname()[1]}", connect_timeout=0.3)
    finally:
        srv.close()


def test_bus_specs_name_both_ends_and_bad_ones_say_why():
    assert str(parse_bus_spec("cannelloni:127.0.0.1:20000")) == "cannelloni:127.0.0.1:20000"
    assert str(parse_bus_spec("cannelloni-server:[::1]:0")) == "cannelloni-server:[::1]:0"
    for bad, why in [("cannelloni:127.0.0.1", "HOST:PORT"), ("cannelloni:127.0.0.1:0", "1..65535"),
                     ("cannelloni:localhost:70000", "1..65535")]:
        with pytest.raises(ValueError, match=why):
            parse_bus_spec(bad)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(BusUnavailable, match="refused.*sea sim --bus cannelloni-server"):
        open_bus(f"cannelloni:127.0.0.1:{port}")


# ---------------------------------------------------------------------------- the stack on it
def client_spec(ready: str) -> str:
    """The client's bus spec from the line `sea sim --bus cannelloni-server:127.0.0.1:0`
    prints once its modules have booted: "... (clients: --bus cannelloni:127.0.0.1:PORT)"."""
    assert "(clients: --bus cannelloni:127.0.0.1:" in ready, ready
    return ready.split("--bus ")[1].split(")")[0]


def test_the_driver_cycles_simulated_modules_served_over_cannelloni(server):
    """SimulatedModules serving on the server (their own thread), ModuleGroup on a client:
    the setpoints of a cycle go in one write, the FEEDBACK of a SYNC comes back in one."""
    sim = SimulatedModules(server, "snake18", mode="realtime", rate=100.0)
    sim.start()
    try:
        client = CannelloniClient(f"127.0.0.1:{server.port}")
        with ModuleGroup(client, range(1, 19), feedback_timeout=0.5) as group:
            assert group.discover(1.0).ok
            group.enable()
            target = 0.3 * np.sin(np.linspace(0, np.pi, 18))
            for c in range(40):
                fb = group.cycle(target * min(1.0, c / 10))
                time.sleep(0.01)
            assert fb.all_fresh
            assert fb.position == pytest.approx(target, abs=0.01)
            counters = group.counters()
            assert counters.bus_errors == 0 and counters.frames_sent > 40 * 6
        client.shutdown()
    finally:
        sim.stop()
    assert sim.firmware.send_all != sim.firmware._one_by_one  # FEEDBACK in one write


def test_the_realtime_loop_holds_200_hz_across_two_processes():
    """`sea sim --bus cannelloni-server:127.0.0.1:0 --mode realtime` and `sea control --bus
    cannelloni:... --realtime --rate 200`: 3 s with no module lost, nine in ten periods kept
    and most feedback back in time. The margin (the round trip against the 5 ms period, 10
    minutes held) is bench/remote_loop.py's figure, in BENCHMARKS.md."""
    summary = realtime_across("cannelloni-server:127.0.0.1:0", client_spec, 200.0)
    loop = summary["loop"]
    assert loop["cycles"] >= 0.9 * 700  # of 700: the ramp in and 3 s
    assert loop["missing_feedback"] < 0.1 * loop["module_cycles"]


def test_a_server_gone_mid_run_stops_the_driver_with_a_clear_error(server):
    sim = SimulatedModules(server, "snake18", mode="realtime", rate=100.0)
    sim.start()
    client = CannelloniClient(f"127.0.0.1:{server.port}")
    try:
        with ModuleGroup(client, range(1, 19), feedback_timeout=0.2) as group:
            assert group.discover(1.0).ok
            group.enable()
            assert group.cycle(np.zeros(18)).all_fresh
            sim.stop()
            server.shutdown()
            with pytest.raises(DriverError, match="receive failed.*PeerClosed.*closed the conn"):
                for _ in range(50):
                    group.cycle(np.zeros(18))
                    time.sleep(0.01)
    finally:
        client.shutdown()


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=64))
def test_any_bytes_from_a_client_give_frames_or_drop_it_and_never_break_the_server(junk):
    """After the banner a client sends anything: the server hands out the whole frames before
    the first bad length and drops the client there, or keeps it waiting for the rest of a
    frame; its other clients are served either way. (The frames before a bad length are
    cannelloni's: the stream was good up to there.)"""
    server = CannelloniServer("127.0.0.1:0")
    try:
        good = connect(server)
        raw = socket.create_connection(("127.0.0.1", server.port))
        raw.sendall(b"CANNELLONIv1" + junk)
        try:
            expected, bad = decode(junk)[0], None
        except WireError as exc:
            expected, bad = exc.frames, exc
        got = pump(server, lambda g: bool(server.dropped) or (bad is None
                                                                and len(g) >= len(expected)),
                   timeout=2.0)
        assert [(m.arbitration_id, bytes(m.data)) for m in got] == \
            [(m.arbitration_id, bytes(m.data)) for m in expected]
        assert bool(server.dropped) == (bad is not None), server.dropped
        good.send(msg(0x7F, b"\x01"))
        after = pump(server, lambda g: any(m.arbitration_id == 0x7F for m in g))
        assert after[-1].arbitration_id == 0x7F and bytes(after[-1].data) == b"\x01"
        raw.close()
        good.shutdown()
    finally:
        server.shutdown()


def test_a_lockstep_run_over_cannelloni_is_the_embedded_run_bit_for_bit(tmp_path):
    """The same controller on the same world, lockstep: through `sea sim` across the stream,
    and on the embedded simulator in one process. Every /joints record (setpoints sent,
    positions, deflections, torques back) is the same, to the bit: the stream carries the
    frames, batched or not, as the in-process bus does."""
    args = ["--duration", "2", "--ramp", "0.5", "--quiet", "--no-can-log"]
    sim = subprocess.Popen([sys.executable, "-m", "tools.cli", "sim", "--bus",
                            "cannelloni-server:127.0.0.1:0"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        spec = client_spec(sim.stdout.readline())
        assert main(["control", "--bus", spec, "--log", str(tmp_path / "tcp.mcap"), *args]) == 0
    finally:
        sim.terminate()
        sim.wait(10)
    assert main(["control", "--sim", "ideal", "--log", str(tmp_path / "emb.mcap"), *args]) == 0
    runs = [[(t, m["setpoint"], m["position"], m["deflection"], m["torque"], m["phase"])
             for _, t, m in read_messages(tmp_path / name, {"/joints"})]
            for name in ("tcp.mcap", "emb.mcap")]
    assert len(runs[0]) == 300 and runs[0] == runs[1]  # the ramps and 2 s at 100 Hz


def test_a_send_with_a_timeout_to_a_server_that_reads_nothing_fails_whole():
    """A server that stops reading: once the socket's buffers are full, `send(timeout=...)`
    raises within about the timeout and sends no part of the frame (the stream stays whole)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    done = threading.Event()

    def serve():
        conn, _ = srv.accept()
        conn.sendall(b"CANNELLONIv1")
        done.wait(10)  # reads nothing
        conn.close()
    threading.Thread(target=serve, daemon=True).start()
    client = CannelloniClient(f"127.0.0.1:{srv.getsockname()[1]}")
    try:
        frame = msg(0x10, bytes(8))
        with pytest.raises(can.CanOperationError, match="has taken no bytes for 0.05 s"):
            for _ in range(2_000_000):  # megabytes of frames fill the loopback buffers
                client.send(frame, timeout=0.05)
        start = time.monotonic()
        with pytest.raises(can.CanOperationError):
            client.send(frame, timeout=0.05)
        assert time.monotonic() - start < 1.0
    finally:
        done.set()
        client.shutdown()
        srv.close()
