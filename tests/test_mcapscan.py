"""The log's fast reader (tools/logs/scan.py) against the mcap library's own readers, on a real
run's log: the same records, finished or torn anywhere, and the JSON read back as `json` reads
it."""

from __future__ import annotations

import json
import math

from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from tools.logs.writer import LogFile
from tools.logs.reader import read_messages, read_metadata, records
from tools.logs.scan import scan


def library_messages(path) -> list[tuple[str, int, bytes]]:
    """A finished file's messages by the mcap library's indexed reader (in log time order)."""
    with open(path, "rb") as f:
        return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages()]


def library_records(path):
    """Every record the mcap library's StreamReader reads, in file order, up to the first
    incomplete one."""
    with open(path, "rb") as f:
        it = iter(StreamReader(f, skip_magic=False).records)
        while True:
            try:
                yield next(it)
            except Exception:  # StopIteration at the end, EndOfFile or a torn record
                return


def stream_messages(path, read=library_records) -> list[tuple[str, int, bytes]]:
    """Any file's messages in file order, by the mcap library's StreamReader (or `read`), up
    to the first incomplete record."""
    channels, out = {}, []
    for r in read(path):
        if hasattr(r, "topic"):
            channels[r.id] = r.topic
        elif isinstance(r, Message) and r.channel_id in channels:
            out.append((channels[r.channel_id], r.log_time, r.data))
    return out


def scanned_messages(path) -> list[tuple[str, int, bytes]]:
    channels, out = {}, []
    for record in scan(path):
        if type(record) is tuple:
            out.append((channels[record[0]], record[1], record[2]))
        elif hasattr(record, "topic"):
            channels[record.id] = record.topic
    return out


def same(a, b) -> bool:
    """Equal values of equal types (NaN equal to NaN)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return a == b


def test_a_finished_log_reads_as_the_mcap_library_reads_it(run_log):
    want = library_messages(run_log)
    assert len({topic for topic, _, _ in want}) >= 9  # /joints ... /scene, /tf, /com, /log
    assert sorted(scanned_messages(run_log)) == sorted(want)
    assert scanned_messages(run_log) == stream_messages(run_log)  # and in file order
    assert stream_messages(run_log, records) == stream_messages(run_log)  # the readers' records
    with open(run_log, "rb") as f:
        summary = make_reader(f).get_summary()
    assert len(want) == summary.statistics.message_count
    library = {r.name: dict(r.metadata) for r in StreamReader(open(run_log, "rb")).records
               if type(r).__name__ == "Metadata"}
    assert read_metadata(run_log) == library and "time" in library


def test_a_torn_log_reads_to_the_same_record_as_the_stream_reader(run_log, tmp_path):
    """Cut anywhere (a killed writer), the file reads up to its last complete record: the
    messages the mcap library's StreamReader gets from it."""
    data = run_log.read_bytes()
    torn = tmp_path / "torn.mcap"
    for cut in [9, 20, 100, *range(1000, len(data), len(data) // 13), len(data) - 30]:
        torn.write_bytes(data[:cut])
        assert scanned_messages(torn) == stream_messages(torn) == \
            stream_messages(torn, records), cut
    torn.write_bytes(data[:2000] + b"\x06" + (2 ** 63).to_bytes(8, "little"))  # garbage length
    assert len(scanned_messages(torn)) <= len(library_messages(run_log))


def test_json_messages_read_back_as_json_reads_them(run_log, tmp_path):
    """orjson reads what orjson wrote; what tools.logs.writer.encode left to `json` (NaN,
    infinities, integers beyond 64 bits) and strings with JSON's separators take `json`."""
    ours = {"/joints", "/shape", "/loop", "/events", "/can", "/world"}
    got = [m for _, _, m in read_messages(run_log, ours)]
    want = [json.loads(data) for topic, _, data in stream_messages(run_log) if topic in ours]
    assert len(got) == len(want) > 100 and all(same(a, b) for a, b in zip(got, want))
    path = tmp_path / "edge.mcap"
    log = LogFile(path)
    edge = [{"level": "info", "kind": "x", "text": "a: b, c"},
            {"cycle": 2 ** 70, "phase": "run", "execution": float("nan")},
            {"cycle": -(2 ** 63) - 1, "phase": "run", "lateness": float("inf")},
            {"cycle": 2 ** 64 - 1, "phase": "run", "execution": 1e-7, "period": 5e-324}]
    for i, m in enumerate(edge):
        log.write(("/events" if "text" in m else "/loop", i * 0.01, dict(m)))
    log.finish()
    got = [m for _, _, m in read_messages(path, {"/events", "/loop"})]
    raw = [json.loads(data) for topic, _, data in stream_messages(path)
           if topic in ("/events", "/loop")]
    assert len(got) == len(edge) and all(same(a, b) for a, b in zip(got, raw))
    assert type(got[1]["cycle"]) is int and got[1]["cycle"] == 2 ** 70


def test_lz4_and_uncompressed_chunks_read_and_are_checked(tmp_path):
    """Chunks as other writers make them (the mcap library's, lz4 or none): the same messages
    as the library reads, and a flipped byte in one is damage, not data."""
    from mcap.writer import CompressionType, Writer
    from tools.logs.scan import DamagedLog
    for compression in (CompressionType.LZ4, CompressionType.NONE):
        path = tmp_path / f"{compression.name}.mcap"
        with open(path, "wb") as f:
            w = Writer(f, chunk_size=2048, compression=compression)
            w.start()
            sid = w.register_schema("s", "jsonschema", b"{}")
            cid = w.register_channel("/t", "json", sid)
            for i in range(400):
                w.add_message(cid, i, json.dumps({"i": i}).encode(), i)
            w.finish()
        assert scanned_messages(path) == stream_messages(path)
        assert len(scanned_messages(path)) == 400
        with open(path, "rb") as f:
            chunk = make_reader(f).get_summary().chunk_indexes[1]
        data = bytearray(path.read_bytes())
        data[chunk.chunk_start_offset + chunk.chunk_length - 20] ^= 0xFF  # in its records
        bad = tmp_path / "bad.mcap"
        bad.write_bytes(bytes(data))
        try:
            got = scanned_messages(bad)
        except DamagedLog:
            continue
        raise AssertionError(f"{compression.name}: {len(got)} messages read from a damaged file")
