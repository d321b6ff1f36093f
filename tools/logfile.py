"""One MCAP run log being written: its channels (JSON schemas, which Foxglove plots without
extensions), the JSON encoding of each message, zstd chunks of 32 KiB, each flushed to disk
as it completes (a killed writer loses at most the chunk being filled). `tools.logwriter` runs
it in a process of its own; `tools.mcaplog.McapLog` is what the daemon writes to."""

from __future__ import annotations

import json
from pathlib import Path

import orjson
from mcap.writer import CompressionType, Writer

CHUNK = 32 * 1024

_ARRAY = {"type": "array", "items": {"type": "number"}}
SCHEMAS = {
    "/joints": {"title": "sea.Joints", "type": "object", "properties": {
        "setpoint": _ARRAY, "position": _ARRAY, "deflection": _ARRAY, "torque": _ARRAY,
        "status": {"type": "array", "items": {"type": "integer"}},
        "fresh": {"type": "array", "items": {"type": "boolean"}}}},
    "/shape": {"title": "sea.Shape", "type": "object", "properties": {
        "names": {"type": "array", "items": {"type": "string"}}, "sigma_0": _ARRAY,
        "sigma_d": _ARRAY, "force": _ARRAY, "projected": _ARRAY}},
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
    "/world": {"title": "sea.World", "type": "object", "properties": {
        "modules": {"type": "array", "items": _ARRAY}, "com": _ARRAY}},
}


def encode(message: dict) -> bytes:
    """The message as JSON, which reads back to the same values as `json.dumps` gives.

    orjson does it 20 times as fast (35 us to 1.6 us for a /joints record: the floats' shortest
    round-trip digits, in Rust); json's encoding was about a tenth of an experiment's CPU, all
    of it in the writer process. Its text differs only in spelling (1e-7 for 1e-07) except in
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


class LogFile:
    def __init__(self, path: str | Path, metadata: dict[str, dict[str, str]] | None = None):
        self.path = Path(path)
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, chunk_size=CHUNK, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="shape-compliance")
        self._channels: dict[str, int] = {}
        for topic, schema in SCHEMAS.items():
            sid = self._writer.register_schema(schema["title"], "jsonschema",
                                               json.dumps(schema).encode())
            self._channels[topic] = self._writer.register_channel(topic, "json", sid)
        for name, data in (metadata or {}).items():
            self._writer.add_metadata(name, {k: str(v) for k, v in data.items()})
        self._written_bytes = 0
        self.written = 0

    def write(self, item) -> None:
        """(topic, t, message): a message at t seconds (a dict, or for /can a list of (time,
        arbitration id, data bytes)); or (None, name, data): a metadata record."""
        topic, t, message = item
        if topic is None:
            self._writer.add_metadata(t, message)
            return
        ns = int(round(t * 1e9))
        if isinstance(message, list):  # raw /can frames (t, id, bytes)
            message = {"frames": [[round(ft, 6), fid, data.hex()] for ft, fid, data in message]}
        self._writer.add_message(self._channels[topic], ns, encode(message), ns)
        self.written += 1

    def flush_chunks(self) -> None:
        """A chunk went out: put it on the disk (a killed writer keeps every finished chunk)."""
        if self._file.tell() != self._written_bytes:
            self._file.flush()
            self._written_bytes = self._file.tell()

    def finish(self) -> None:
        """The summary and the footer."""
        self._writer.finish()
        self._file.close()
