"""Logs and the live view in Foxglove's terms (issue 17): its well-known schemas, checked
against foxglove-sdk's published ones and decoded with Google's protobuf runtime; the scene's
geometry against the simulator's own record of where the modules were; wall-clock stamps; a
real WebSocket client on a running daemon, on `sea sim --live` and on `sea log serve`; the
renderer; the shipped layout."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader

from foxglove_client import LiveClient
from tools.cli import main
from tools.logs.reader import read_messages, read_metadata

ROOT = Path(__file__).resolve().parents[1]
SEA = [sys.executable, "-m", "tools.cli"]
WELL_KNOWN = {"/scene": "foxglove.SceneUpdate", "/tf": "foxglove.FrameTransforms",
              "/com": "foxglove.PoseInFrame", "/log": "foxglove.Log"}


@pytest.fixture(scope="module")
def demo_log(tmp_path_factory) -> Path:
    """`sea demo`'s log (10 s of control instead of 60)."""
    folder = tmp_path_factory.mktemp("demo")
    log = folder / "demo.mcap"
    assert main(["demo", "--duration", "10", "--quiet", "--log", str(log),
                 "--plot", str(folder / "shape.png")]) == 0
    return log


def _published(name: str):
    import foxglove.messages as fm
    return getattr(fm, name.split(".")[1]).get_schema()


def test_the_scene_is_foxglove_scene_update_and_every_message_decodes(demo_log):
    from tools.logs.protobuf import Decoder
    decoder = Decoder()
    with open(demo_log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        by_topic = {c.topic: c for c in summary.channels.values()}
        for topic, name in WELL_KNOWN.items():
            channel = by_topic[topic]
            schema = summary.schemas[channel.schema_id]
            published = _published(name)
            assert (schema.name, schema.encoding, channel.message_encoding) == (
                name, "protobuf", "protobuf")
            assert schema.data == published.data  # foxglove-sdk's own descriptor, byte for byte
        # the descriptor itself: SceneUpdate's fields as Foxglove's schema defines them
        files = descriptor_pb2.FileDescriptorSet.FromString(
            summary.schemas[by_topic["/scene"].schema_id].data)
        fields = {(m.name, f.name, f.number) for fd in files.file for m in fd.message_type
                  for f in m.field}
        assert {("SceneUpdate", "deletions", 1), ("SceneUpdate", "entities", 2),
                ("CylinderPrimitive", "size", 2), ("SceneEntity", "cylinders", 10)} <= fields
        n = 0
        for schema, channel, message in reader.iter_messages(topics=["/scene"]):
            parsed = decoder.parse(schema, message.data)
            assert parsed.SerializeToString() == message.data  # nothing unknown, nothing lost
            n += 1
    assert n == 140  # 10 Hz over 2 + 10 + 2 s: control and both ramps


def test_the_scene_puts_each_module_where_the_world_says_it_was(demo_log):
    """Two records of one moment: /scene's cylinders (the simulator's link angles and module
    centres, through the writer) against /world's module centres (sampled beside them)."""
    world = {round(t, 6): m for _, t, m in read_messages(demo_log, {"/world"})}
    meta = read_metadata(demo_log)
    pegs = np.array(json.loads(meta["world"]["pegs"])).reshape(-1, 2)
    checked = 0
    for _, t, scene in read_messages(demo_log, {"/scene"}):
        ents = {e["id"]: e for e in scene["entities"]}
        centres = np.array([[ents[f"module {i}"]["cylinders"][0]["pose"]["position"][k]
                             for k in "xy"] for i in range(1, 19)])
        np.testing.assert_allclose(centres, world[round(t, 6)]["modules"], atol=2e-5)
        cyl = ents["module 1"]["cylinders"][0]
        assert cyl["size"]["z"] == pytest.approx(0.0639)  # a module's length, along its axis
        if "world" in ents:  # the pegs, once a second: those the log's metadata names
            got = np.array([[c["pose"]["position"]["x"], c["pose"]["position"]["y"]]
                            for c in ents["world"]["cylinders"]])
            np.testing.assert_allclose(got, pegs, atol=1e-5)
            checked += 1
    assert checked == 14  # one a second of 14 s
    # the modules lie along their chain: each cylinder's axis points to its neighbour
    last = ents
    axis = []
    for i in range(1, 19):
        q = last[f"module {i}"]["cylinders"][0]["pose"]["orientation"]
        w, x, y, z = q["w"], q["x"], q["y"], q["z"]
        axis.append([2 * (x * z + w * y), 2 * (y * z - w * x)])  # the rotated z axis, in xy
    chain = np.diff(centres, axis=0)
    cos = np.abs(np.sum(np.array(axis[:-1]) * chain, 1)) / np.linalg.norm(chain, axis=1)
    assert np.median(cos) > 0.95


def test_a_log_is_stamped_from_its_wall_clock_start(tmp_path):
    before = time.time_ns()
    log = tmp_path / "rt.mcap"
    assert main(["control", "--sim", "free", "--realtime", "--duration", "1", "--ramp", "0.2",
                 "--log", str(log), "--quiet", "--max-overrun-fraction", "0.5"]) == 0
    after = time.time_ns()
    start = int(read_metadata(log)["time"]["start_ns"])
    assert before < start < after
    with open(log, "rb") as f:
        stamps = [m.log_time for _, _, m in make_reader(f).iter_messages(topics=["/loop"])]
    assert before < stamps[0] and stamps[-1] < after  # wall clock, not 1970
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))
    runs = [t for _, t, _ in read_messages(log, {"/loop"})]
    assert runs[0] == pytest.approx(0.0) and runs[-1] == pytest.approx(1.39, abs=0.011)
    # realtime: the last stamp is about the wall time at the end of the run's 1.4 s
    assert abs((stamps[-1] - start) / 1e9 - 1.39) < 0.02


def test_events_go_to_the_log_panel_with_their_levels(tmp_path):
    log = tmp_path / "limited.mcap"
    assert main(["control", "--sim", "free", "--duration", "1", "--ramp", "0.2", "--quiet",
                 "--set", "speed_limit=0.2", "--log", str(log)]) in (0, 1)
    events = [m for _, _, m in read_messages(log, {"/events"})]
    logs = [m for _, _, m in read_messages(log, {"/log"})]
    assert [(m["kind"], m["text"]) for m in events] == [(m["name"], m["message"]) for m in logs]
    levels = {m["kind"]: m["level"] for m in events}
    assert levels["limited"] == "warning"
    assert {m["name"]: m["level"] for m in logs}["limited"] == "WARNING"
    assert {m["name"]: m["level"] for m in logs}["start"] == "INFO"


def _start(*argv: str) -> tuple[subprocess.Popen, str]:
    """A `sea` process serving a live view, and its ws:// address (from its stderr)."""
    proc = subprocess.Popen([*SEA, *argv], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline() if "serve" not in argv else proc.stdout.readline()
    found = re.search(r"ws://[\d.]+:\d+", line)
    if not found:
        proc.kill()
        raise AssertionError(f"no address in {line!r}: {proc.communicate()}")
    return proc, found.group(0)


def test_a_running_daemon_serves_its_channels_live():
    proc, url = _start("control", "--sim", "rocks:1", "--realtime", "--duration", "6",
                       "--live", "0", "--watchdog-ms", "1000", "--lost-after", "50",
                       "--max-overrun-fraction", "0.5")
    assert url.startswith("ws://127.0.0.1:")  # loopback unless --live-host says otherwise
    client = LiveClient(url)
    try:
        channels = client.wait_for_topics({*WELL_KNOWN, "/joints", "/shape", "/loop"})
        for topic, name in WELL_KNOWN.items():
            assert (channels[topic]["schemaName"], channels[topic]["encoding"]) == (
                name, "protobuf")
        assert channels["/joints"]["schemaName"] == "sea.Joints"
        assert client.server_info["name"] == "shape-compliance"
        client.subscribe(channels["/scene"])
        client.subscribe(channels["/joints"])
        got = client.messages(60)
        assert proc.poll() is None  # while the loop runs
        scenes = [m for topic, _, m in got if topic == "/scene"]
        assert len(scenes) >= 3
        ids = {e["id"] for m in scenes for e in m["entities"]}
        assert {f"module {i}" for i in range(1, 19)} <= ids and "world" in ids
        rocks = [e for m in scenes for e in m["entities"] if e["id"] == "world"][0]["cubes"]
        assert len(rocks) >= 10  # the pile's rocks, as boxes
        stamps = [t for _, t, _ in got]
        assert abs(stamps[-1] - time.time_ns()) < 2e9  # realtime: wall-clock stamps
    finally:
        client.close()
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, out + err


def test_sea_sim_and_sea_log_serve_serve_the_same_view(demo_log):
    proc, url = _start("sim", "--bus", "virtual:live-test", "--world", "pegs:1",
                       "--mode", "realtime", "--live", "0")
    try:
        client = LiveClient(url)
        client.subscribe(client.wait_for_topics({"/scene"})["/scene"])
        (topic, _, scene), = client.messages(1)
        assert len([e for e in scene["entities"] if e["id"].startswith("module")]) == 18
        client.close()
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    proc, url = _start("log", "serve", str(demo_log), "--port", "0", "--speed", "20")
    try:
        client = LiveClient(url)
        channels = client.wait_for_topics({"/scene", "/joints"})
        assert channels["/scene"]["schemaName"] == "foxglove.SceneUpdate"
        client.subscribe(channels["/joints"])
        got = client.messages(20)
        assert all(m["names"][0] == "module 1" for _, _, m in got)
        client.close()
    finally:
        proc.terminate()
        proc.communicate(timeout=30)


def test_sea_log_render_draws_the_planar_and_the_3d_worlds(demo_log, tmp_path):
    from matplotlib.image import imread
    assert main(["control", "--sim", "rocks:1", "--duration", "2", "--ramp", "0.5", "--quiet",
                 "--log", str(tmp_path / "rocks.mcap")]) == 0
    for log, name in ((demo_log, "planar.png"), (tmp_path / "rocks.mcap", "rocks.png")):
        out = tmp_path / name
        assert main(["log", "render", str(log), "-o", str(out)]) == 0
        image = imread(out)
        assert image.shape[1] > 1000 and image[..., :3].std() > 0.05  # four panels, not blank
    assert main(["log", "render", str(tmp_path / "rocks.mcap"), "-o",
                 str(tmp_path / "r.gif"), "--every", "10"]) == 0
    assert (tmp_path / "r.gif").stat().st_size > 10_000


def test_a_run_picture_shows_the_whole_board_its_hull_and_the_heading(demo_log):
    """The demo's log (a held heading, 10 s: the snake is still near the entry): the top
    view's extent covers every peg of the board, not just the snake's reach; the hull is the
    pegs' convex hull; the heading panel has the commanded heading (0), the estimate, and
    the truth, the estimate within 10 deg of it."""
    from sim.world.pegs import parse_board
    from tools.cli.log import heading_series
    from tools.logs import render
    updates, world, chassis, mode = [], [], [], []
    for topic, t, m in read_messages(demo_log, {"/scene", "/world", "/chassis", "/mode"}):
        {"/scene": updates, "/world": world, "/chassis": chassis, "/mode": mode}[topic].append(
            (t, m))
    shots = render.shots(updates)
    board = parse_board("pegs:1").centres  # every peg (the lane's few cleared in the world)
    low, high = render._limits("top", shots)
    assert (low[:2] <= board.min(axis=0)).all() and (high[:2] >= board.max(axis=0)).all()
    reach_low, reach_high = render.bounds(shots, robot_only=True)
    assert high[0] > reach_high[0] + 0.5  # the board runs on well past the snake
    hull = render.peg_hull(shots[0])
    assert len(hull) >= 3 and (hull >= low[:2]).all() and (hull <= high[:2]).all()
    assert np.ptp(hull[:, 0]) > 2.2 and np.ptp(hull[:, 1]) > 1.2  # the 2.5 x 1.5 m board's
    series = heading_series(chassis, mode, [w for w in world if w[1].get("phase", "run")
                                            == "run"])
    assert set(series) == {"t", "estimate", "target", "truth"}
    assert np.all(series["target"] == 0.0)
    assert np.abs(series["estimate"] - series["truth"]).max() < 10.0


def test_the_shipped_layout_is_the_generated_one_and_names_logged_topics(demo_log):
    from tools.logs.foxglove_layout import layout_json
    shipped = (ROOT / "docs" / "foxglove-layout.json").read_text()
    assert shipped == layout_json()
    text = json.dumps(json.loads(shipped))
    topics = {t for t, _, _ in read_messages(demo_log, {"/scene", "/log", "/shape", "/joints",
                                                        "/loop", "/com", "/chassis"})}
    named = set(re.findall(r'"(/[a-z]+)(?:[."])', text))
    assert named and named <= topics


def test_raw_frames_can_be_logged_one_message_each_with_their_fields(tmp_path):
    log = tmp_path / "frames.mcap"
    assert main(["control", "--sim", "free", "--duration", "0.3", "--ramp", "0.1", "--quiet",
                 "--can-frames", "--log", str(log)]) == 0
    batched = [f for _, _, m in read_messages(log, {"/can"}) for f in m["frames"]]
    frames = [(t, m) for _, t, m in read_messages(log, {"/can/frame"})]
    assert len(frames) == len(batched) > 500
    assert [(round(t, 6), m["id"], m["data"]) for t, m in frames] == [tuple(f) for f in batched]
    kinds = {m["kind"] for _, m in frames}
    assert {"SYNC", "GROUP_POS", "FEEDBACK", "HEARTBEAT"} <= kinds
    # a second record of the same feedback: node 1's decoded torques hold every /joints value
    torques = {m["fields"]["torque"] for _, m in frames
               if m["kind"] == "FEEDBACK" and m["node"] == 1}
    logged = {m["torque"][0] for _, _, m in read_messages(log, {"/joints"})}
    assert logged <= torques


def test_a_taken_port_is_the_environment_with_a_clear_error(tmp_path, capsys):
    import socket
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        log = tmp_path / "run.mcap"
        code = main(["control", "--sim", "free", "--duration", "0.2", "--live", str(port),
                     "--log", str(log)])
        err = capsys.readouterr().err
        assert code == 3 and f"cannot serve the live view on ws://127.0.0.1:{port}" in err
        assert not log.exists()  # nothing half-made left behind
        assert main(["log", "serve", str(tmp_path / "none.mcap"), "--port", str(port)]) == 2
        assert main(["sim", "--bus", "virtual:x", "--live", "0"]) == 2  # no world to show
        assert "--live shows a world" in capsys.readouterr().err


def test_the_estimated_chassis_is_a_frame_on_tf_turned_as_chassis_says(demo_log):
    """`world` -> `chassis` on /tf at 10 Hz: the rotation is the /chassis estimate's roll,
    pitch and yaw of that moment, placed at the latest /world's centre of mass."""
    from tools.logs.protobuf import Decoder
    from controller.estimation.rotations import from_euler_zyx
    decoder = Decoder()
    estimate = {round(t, 6): m for _, t, m in read_messages(demo_log, {"/chassis"})}
    frames = []
    with open(demo_log, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=["/tf"]):
            for tf in decoder.parse(schema, message.data).transforms:
                if tf.child_frame_id == "chassis":
                    frames.append(tf)
    assert len(frames) == 140  # 10 Hz over 2 + 10 + 2 s
    start = int(read_metadata(demo_log)["time"]["start_ns"])
    for tf in frames[::20]:
        t = round((tf.timestamp.seconds * 10**9 + tf.timestamp.nanos - start) / 1e9, 6)
        m = estimate[t]
        q = tf.rotation
        w, x, y, z = q.w, q.x, q.y, q.z
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        assert np.allclose(r, from_euler_zyx(m["roll"], m["pitch"], m["yaw"]), atol=1e-9)
