"""A log with a damaged chunk in its middle, through every reader (issue 32, items 1 to 3): `sea
log info` names the span and exits 2, `recover` keeps the chunks after it and writes each
channel once, `candump` and `export` stop with the damage named, and a torn tail (a killed
run's) is no damage. What the damaged chunk held is counted independently, with the mcap
library's own decompression and record reader, from the undamaged file."""

from __future__ import annotations

import io
import json
from collections import Counter

from mcap.reader import make_reader
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, get_chunk_data_stream

from tools.cli import main
from tools.logs.reader import read_messages, read_metadata
from tools.logs.run_log import McapLog


def summary_of(path):
    with open(path, "rb") as f:
        return make_reader(f).get_summary()


def topics_in_chunk(path, index) -> Counter:
    """The messages a chunk holds, by topic: the mcap library decompresses it and checks its
    CRC, and its StreamReader reads the records."""
    summary = summary_of(path)
    with open(path, "rb") as f:
        f.seek(index.chunk_start_offset + 9)  # past the opcode and the length
        chunk = Chunk.read(ReadDataStream(io.BytesIO(f.read(index.chunk_length - 9))))
    stream, length = get_chunk_data_stream(chunk, validate_crc=True)
    records = iter(StreamReader(io.BytesIO(stream.read(length)), skip_magic=True).records)
    topics: Counter = Counter()
    while True:
        try:
            r = next(records)
        except EndOfFile:  # a chunk's records have no footer after them
            return topics
        if isinstance(r, Message):
            topics[summary.channels[r.channel_id].topic] += 1


def damaged_copy(src, dst, k=None):
    """`src` with 200 bytes flipped inside chunk k's compressed data (the middle one)."""
    chunks = summary_of(src).chunk_indexes
    index = chunks[len(chunks) // 2 if k is None else k]
    data = bytearray(src.read_bytes())
    at = index.chunk_start_offset + index.chunk_length // 2
    data[at:at + 200] = bytes(b ^ 0xFF for b in data[at:at + 200])
    dst.write_bytes(bytes(data))
    return index


def test_info_names_the_damaged_chunk_and_exits_2(chunked_log, tmp_path, capsys):
    bad = tmp_path / "corrupt.mcap"
    index = damaged_copy(chunked_log, bad)
    lost = topics_in_chunk(chunked_log, index)
    assert main(["log", "info", str(bad), "--json"]) == 2
    s = json.loads(capsys.readouterr().out)
    (d,) = s["damage"]
    assert d["chunks"] == 1 and d["messages"] == sum(lost.values()) > 0
    assert d["bytes"][0] == index.chunk_start_offset
    assert s["messages_lost"] == sum(lost.values())
    start_ns = int(s["metadata"]["time"]["start_ns"])
    assert d["from_s"] == round((index.message_start_time - start_ns) / 1e9, 3)
    assert d["to_s"] == round((index.message_end_time - start_ns) / 1e9, 3)
    whole = summary_of(chunked_log).statistics.channel_message_counts
    channels = summary_of(chunked_log).channels
    for cid, n in whole.items():  # every other message was read, after the damage too
        topic = channels[cid].topic
        assert s["channels"][topic]["messages"] == n - lost[topic]
    assert main(["log", "info", str(bad)]) == 2
    out = capsys.readouterr().out
    assert f"DAMAGED: bytes {index.chunk_start_offset} to " in out
    assert f"(1 chunk, {sum(lost.values())} messages, " in out and "sea log recover" in out


def test_recover_keeps_every_good_chunk_and_each_channel_once(chunked_log, tmp_path, capsys):
    bad, fixed = tmp_path / "corrupt.mcap", tmp_path / "fixed.mcap"
    index = damaged_copy(chunked_log, bad)
    lost = sum(topics_in_chunk(chunked_log, index).values())
    assert main(["log", "recover", str(bad), "-o", str(fixed)]) == 2
    err = capsys.readouterr().err
    assert "dropped, damaged: bytes" in err and f"1 chunk, {lost} messages" in err
    whole, got = summary_of(chunked_log), summary_of(fixed)
    assert got.statistics.message_count == whole.statistics.message_count - lost
    assert len(got.channels) == len(whole.channels) and len(got.schemas) == len(whole.schemas)
    assert max(m.log_time for _, _, m in make_reader(open(fixed, "rb")).iter_messages()) == \
        whole.statistics.message_end_time  # the last chunk's messages are there
    # an undamaged finished log: the same channels, once each (its summary repeats them)
    assert main(["log", "recover", str(chunked_log), "-o", str(fixed)]) == 0
    got = summary_of(fixed)
    assert len(got.channels) == len(whole.channels)
    assert got.statistics.message_count == whole.statistics.message_count
    capsys.readouterr()
    assert main(["log", "recover", str(fixed), "-o", str(fixed)]) == 2  # not over itself
    assert "give another output file" in capsys.readouterr().err
    assert summary_of(fixed).statistics.message_count == whole.statistics.message_count


def test_candump_export_and_serve_stop_at_the_damage_and_say_so(chunked_log, tmp_path, capsys):
    bad = tmp_path / "corrupt.mcap"
    damaged_copy(chunked_log, bad, k=1)
    assert main(["log", "candump", str(bad)]) == 2
    captured = capsys.readouterr()
    assert "damaged at byte" in captured.err and "sea log recover" in captured.err
    assert main(["log", "export", str(bad), "--csv", "/joints", "-o",
                 str(tmp_path / "j.csv")]) == 2
    assert "damaged at byte" in capsys.readouterr().err
    assert main(["log", "serve", str(bad), "--port", "0"]) == 2  # before it serves anything
    assert "damaged at byte" in capsys.readouterr().err
    assert main(["log", "candump", str(chunked_log)]) == 0  # the undamaged one reads whole


def test_damage_in_a_file_without_its_summary_is_found_and_read_past(chunked_log, tmp_path,
                                                                       capsys):
    """A killed run's file (no summary) with a damaged chunk: the next good chunk is found by
    looking for it, and what follows is read."""
    bad = tmp_path / "corrupt.mcap"
    index = damaged_copy(chunked_log, bad)
    data_end = summary_of(chunked_log).chunk_indexes[-1]
    cut = data_end.chunk_start_offset + data_end.chunk_length // 2  # torn in the last chunk
    bad.write_bytes(bad.read_bytes()[:cut])
    damage = []
    times = [t for _, t, _ in read_messages(bad, {"/joints"}, damage=damage)]
    (d,) = damage
    assert d.start == index.chunk_start_offset and d.chunks == 1
    assert d.messages == sum(topics_in_chunk(chunked_log, index).values())
    start_ns = int(read_metadata(bad)["time"]["start_ns"])
    assert times == sorted(times) and times[-1] > (index.message_end_time - start_ns) / 1e9
    assert main(["log", "info", str(bad)]) == 2
    out = capsys.readouterr().out
    assert "UNFINISHED" in out and "DAMAGED" in out


def test_a_torn_tail_is_no_damage(chunked_log, tmp_path, capsys):
    torn = tmp_path / "torn.mcap"
    last = summary_of(chunked_log).chunk_indexes[-1]
    torn.write_bytes(chunked_log.read_bytes()[:last.chunk_start_offset + last.chunk_length // 2])
    assert main(["log", "info", str(torn)]) == 0
    out = capsys.readouterr().out
    assert "UNFINISHED" in out and "DAMAGED" not in out


def test_a_log_without_a_stop_record_says_the_run_was_killed(tmp_path, capsys):
    """What a SIGKILLed daemon leaves (its writer finishes the file): finished, but no event
    that ends a run. tests/test_control.py kills a real daemon for the same."""
    path = tmp_path / "killed.mcap"
    log = McapLog(path, metadata={"run": {"robot": "snake18"}}, process=False)
    log.write("/events", 0.0, {"level": "info", "kind": "start", "text": "a run"})
    log.close()
    assert main(["log", "info", str(path)]) == 0
    assert "finished, but the run ended without a stop record (killed?)" in \
        capsys.readouterr().out
