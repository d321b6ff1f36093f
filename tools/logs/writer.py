"""One run's log being written, and its live view: foxglove-sdk (MCAP writing, Foxglove's
well-known schemas and its WebSocket server, in Rust). `tools.logs.writer_process` runs it in
a process of its own; `tools.logs.run_log.McapLog` is what the daemon writes to.

Channels (docs/daemon.md, "Logs"):
- ours, JSON with a JSON schema (Foxglove plots them by message path): `/joints`, `/imu`,
  `/chassis` (tools/logs/channels.py), `/shape`, `/mode`, `/loop`, `/events`, `/can`, `/world`
  (SCHEMAS);
- Foxglove's, protobuf, which its panels know by their exact names: `/scene`
  (`foxglove.SceneUpdate`), `/tf` (`foxglove.FrameTransforms`) and `/com`
  (`foxglove.PoseInFrame`), built from `/world` and the latest `/joints` (tools/logs/scene.py),
  and `/tf`'s `chassis` frame from `/chassis`, with or without a world;
  `/log` (`foxglove.Log`): `/events` again, with its levels, for the Log panel.

Time: log time is the run's clock (s since the loop started: wall time in a realtime run,
simulated time in lockstep) plus `start_ns`, the wall clock when it started (the "time"
metadata record), so a viewer shows the date of the run and a realtime run's stamps are wall
clock. `tools.logs.reader.read_messages` gives back the run's clock.

Kills: zstd chunks of CHUNK bytes, each written straight to the file (unbuffered) as it
completes, so a killed writer loses at most the chunk being filled: `sea log recover` rebuilds
a finished file from the rest.
"""

from __future__ import annotations

import datetime
import json
import time
from pathlib import Path

import foxglove
import orjson
from foxglove.channels import (FrameTransformsChannel, LogChannel, PoseInFrameChannel,
                               SceneUpdateChannel)
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import Log, LogLevel
from foxglove.websocket import ServerListener

from .channels import schemas
from .live_view import LIVE_NAME, start_live
from .scene import SceneMessages, chassis_transform, stamp_of

CHASSIS_EVERY = 0.1  # s of the run between the estimated chassis's frames on /tf
CHUNK = 128 * 1024  # uncompressed bytes a chunk holds: about 0.1 s of a 500 Hz run's log

_ARRAY = {"type": "array", "items": {"type": "number"}}
_NAMES = {"type": "array", "items": {"type": "string"}}
SCHEMAS = {
    **schemas(),  # /joints, /imu and /chassis, from the frame table's readings
    "/shape": {"title": "sea.Shape", "type": "object", "properties": {
        "names": _NAMES, "sigma_0": _ARRAY, "sigma_d": _ARRAY, "force": _ARRAY,
        "projected": _ARRAY}},
    "/mode": {"title": "sea.Mode", "type": "object", "properties": {
        "q": {"type": "number", "description": "how far the torques are from repeating with "
                                               "the wave's period (0: stalled)"},
        "stuck": {"type": "number", "description": "1 while the unjamming mode is on"},
        "kappa_u": {"type": "number", "description": "the unjamming turn, rad"},
        "stalls": {"type": "number", "description": "stalls so far"}}},
    "/loop": {"title": "sea.Loop", "type": "object", "properties": {
        "cycle": {"type": "integer"},
        "phase": {"type": "string", "description": "start, run (control) or stop (ramp-out)"},
        "execution": {"type": "number"}, "lateness": {"type": "number"},
        "period": {"type": "number"}, "realtime": {"type": "boolean"},
        "skipped": {"type": "integer", "description": "periods skipped after this cycle"},
        "missing": {"type": "integer", "description": "modules without usable feedback"},
        "implausible": {"type": "integer"}, "limited": {"type": "integer"}}},
    "/events": {"title": "sea.Event", "type": "object", "properties": {
        "level": {"type": "string"}, "kind": {"type": "string"}, "text": {"type": "string"}}},
    "/can": {"title": "sea.CanFrames", "type": "object", "properties": {
        "frames": {"type": "array", "items": {"type": "array"},
                   "description": "[time s, arbitration id, data hex] per frame"}}},
    "/can/frame": {"title": "sea.CanFrame", "type": "object", "properties": {
        "id": {"type": "integer"}, "node": {"type": "integer"}, "kind": {"type": "string"},
        "data": {"type": "string", "description": "hex"},
        "fields": {"type": "object", "description": "the DBC's signals, decoded"}}},
    "/command": {"title": "sea.Command", "type": "object", "properties": {
        "params": {"type": "object", "description": "the steering command as sent"},
        "accepted": {"type": "boolean"}, "reason": {"type": "string"},
        "values": {"type": "object", "description": "the steered parameters then"}}},
    "/world": {"title": "sea.World", "type": "object", "properties": {
        "modules": {"type": "array", "items": _ARRAY}, "com": _ARRAY,
        "phase": {"type": "string", "description": "run (control) or stop (ramp-out)"}}},
}
LEVELS = {"debug": LogLevel.Debug, "info": LogLevel.Info, "warning": LogLevel.Warning,
          "error": LogLevel.Error, "fatal": LogLevel.Fatal}

# control items of the writer's stream, beside (topic, t, message) and (None, name, metadata)
CLOCK = "#clock"  # (CLOCK, start_ns, None): the run's clock starts at this wall time
SCENERY = "#scenery"  # (SCENERY, peak torque N m, Scenery.as_dict()): the world's solids


def encode(message: dict) -> bytes:
    """The message as JSON, which reads back to the same values as `json.dumps` gives.

    orjson does it 20 times as fast (35 us to 1.6 us for a /joints record: the floats' shortest
    round-trip digits, in Rust). Its text differs only in spelling (1e-7 for 1e-07) except in
    two cases, which go through `json` as before: NaN and infinities, which orjson writes as
    null (json writes NaN, which a reader of ours takes back as a float), and a value orjson
    does not take."""
    try:
        out = orjson.dumps(message, option=orjson.OPT_SERIALIZE_NUMPY)
    except TypeError:
        return json.dumps(message).encode()
    if b"null" in out:  # a NaN, an infinity or a None: json's way, which keeps them apart
        return json.dumps(message).encode()
    return out


def frame_message(arbitration_id: int, data: bytes) -> dict:
    """A raw frame as `/can/frame` has it: its kind, node (or group) and decoded fields."""
    from sea_modules.protocol.frames import classify
    out = {"id": arbitration_id, "node": -1, "kind": "unknown", "data": data.hex(), "fields": {}}
    found = classify(arbitration_id)
    if found is None:
        return out
    spec, address = found
    out.update(kind=spec.name, node=address)
    try:
        out["fields"] = {k: (v.item() if hasattr(v, "item") else v)
                         for k, v in spec.decode(data).items()}
    except ValueError as exc:  # a frame the protocol would refuse: kept, with the reason
        out["error"] = str(exc)
    return out


def time_metadata(start_ns: int) -> dict[str, str]:
    utc = datetime.datetime.fromtimestamp(start_ns / 1e9, datetime.timezone.utc)
    return {"start_ns": str(start_ns), "start_utc": utc.isoformat(timespec="milliseconds"),
            "log_time": "start_ns + the run's clock (realtime: wall time; lockstep: simulated)"}


class LogFile:
    """The run's channels in a foxglove-sdk context, with an MCAP file (`path`) and a live
    WebSocket server (`live`: (host, port); port 0 takes a free one) as its sinks: either or
    both. `can_frames`: each raw frame also as a `/can/frame` message, decoded;
    `publish_listener`: what the live view's clients publish (JSON) goes to it (the daemon's
    steering)."""

    def __init__(self, path: str | Path | None, metadata: dict[str, dict[str, str]] | None = None,
                 live: tuple[str, int] | None = None, can_frames: bool = False,
                 publish_listener: ServerListener | None = None):
        if path is None and live is None:
            raise ValueError("a log needs a file, a live view, or both")
        self.path = Path(path) if path is not None else None
        self.context = foxglove.Context()
        self._file = self._writer = self.server = None
        if live is not None:  # first: a port that is taken leaves no file behind
            self.server = start_live(LIVE_NAME, *live, self.context, publish_listener,
                                     client_publish=publish_listener is not None)
        if self.path is not None:
            try:
                self._file = open(self.path, "wb", buffering=0)  # each chunk on disk when done
            except OSError:
                if self.server is not None:
                    self.server.stop()
                raise
            options = MCAPWriteOptions(compression=MCAPCompression.Zstd, chunk_size=CHUNK,
                                       compression_threads=0, profile="")
            self._writer = foxglove.open_mcap(self._file, context=self.context,
                                              writer_options=options)
        self._json = {topic: foxglove.Channel(topic, schema=foxglove.Schema(
            name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()),
            message_encoding="json", context=self.context) for topic, schema in SCHEMAS.items()}
        self._scene = SceneUpdateChannel("/scene", context=self.context)
        self._tf = FrameTransformsChannel("/tf", context=self.context)
        self._com = PoseInFrameChannel("/com", context=self.context)
        self._log = LogChannel("/log", context=self.context)
        self._scenery: SceneMessages | None = None
        self._can_frames = can_frames
        self._joints: dict | None = None
        self._com_at = (0.0, 0.0, 0.0)  # the latest /world's centre of mass (the chassis's place)
        self._chassis_at: float | None = None  # run time of the last chassis frame drawn
        self._started = False
        self.start_ns = time.time_ns()
        self._metadata(metadata or {})
        self.written = 0

    @property
    def port(self) -> int | None:
        return self.server.port if self.server is not None else None

    def _metadata(self, metadata: dict) -> None:
        if self._writer is not None:
            for name, data in metadata.items():
                self._writer.write_metadata(name, {k: str(v) for k, v in data.items()})

    def write(self, item) -> None:
        """(topic, t, message): a message at t s of the run (a dict, or for /can a list of
        (time, arbitration id, data bytes)); (None, name, data): a metadata record; or a
        control item (CLOCK, SCENERY)."""
        topic, t, message = item
        if topic is None:
            self._metadata({t: message})
            return
        if topic == CLOCK:
            if not self._started:  # before any message: the clock every stamp counts from
                self.start_ns = int(t)
            return
        if topic == SCENERY:
            self._scenery = SceneMessages(message, t)
            self._metadata({"scene": {"planar": str(bool(message.get("planar"))).lower(),
                                      "fixed_solids": len(message["fixed"]),
                                      "moving_solids": len(message["moving"])}})
            return
        if not self._started:
            self._started = True
            self._metadata({"time": time_metadata(self.start_ns)})
        ns = self.start_ns + int(round(t * 1e9))
        if topic == "/world":
            poses = message.pop("poses", None)
            self._com_at = message["com"]
            if poses is not None and self._scenery is not None:
                self._world(t, ns, poses, message["com"])
        elif topic == "/joints":
            self._joints = message
        elif topic == "/chassis" and (self._chassis_at is None
                                      or t - self._chassis_at >= CHASSIS_EVERY - 1e-9):
            self._chassis_at = t  # the estimated frame on /tf, at a viewer's rate
            self._tf.log(chassis_transform(ns, message, self._com_at), log_time=ns)
            self.written += 1
        elif topic == "/events":
            self._log.log(Log(timestamp=stamp_of(ns), level=LEVELS.get(
                message.get("level", "info"), LogLevel.Unknown), message=message.get("text", ""),
                name=message.get("kind", "")), log_time=ns)
            self.written += 1
        if isinstance(message, list):  # raw /can frames (t, id, bytes)
            if self._can_frames:
                self._frames(message)
            message = {"frames": [[round(ft, 6), fid, data.hex()] for ft, fid, data in message]}
        self._json[topic].base.log(encode(message), ns)
        self.written += 1

    def _frames(self, frames) -> None:
        """One `/can/frame` message per raw frame, at its own time, with the protocol's fields
        decoded (sea_modules.protocol: the codec the DBC is generated from)."""
        channel = self._json["/can/frame"].base
        for ft, fid, data in frames:
            channel.log(encode(frame_message(fid, data)), self.start_ns + int(round(ft * 1e9)))
            self.written += 1

    def _world(self, t: float, ns: int, poses, com) -> None:
        joints = self._joints or {}
        scene, tf, com_pose = self._scenery.frame(t, ns, poses, com, joints.get("torque"),
                                                  joints.get("deflection"))
        self._scene.log(scene, log_time=ns)
        self._tf.log(tf, log_time=ns)
        self._com.log(com_pose, log_time=ns)
        self.written += 3

    def finish(self) -> None:
        """The summary and the footer; the live view stops."""
        if self._writer is not None:
            self._writer.close()
            self._file.close()
        if self.server is not None:
            self.server.stop()
