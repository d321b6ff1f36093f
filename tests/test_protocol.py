"""Protocol v1: the frame table, our codec against cantools and the shipped DBC."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import cantools
import numpy as np
import pytest
from cantools.database.namedsignalvalue import NamedSignalValue
from hypothesis import given, settings
from hypothesis import strategies as st

from sea_modules.protocol import (
    CONFIG_REQ, FEEDBACK, FRAMES, GROUP_POS, ID_RSP, NMT, POS_CMD, SYNC, InvalidFrame, classify, dbc,
)
from sea_modules.protocol.layout import Field

DBC = Path(dbc.SHIPPED)
DB = cantools.database.load_file(str(DBC))
NODE = 5  # any node the shipped DBC covers


def _message(spec):
    address = {"fixed": 0, "node": NODE, "group": 1}[spec.addressing]
    return DB.get_message_by_frame_id(spec.frame_id(address))


def _cases(spec):
    """(selector value or None, fields) for every layout a frame kind can take."""
    if spec.mux is None:
        return [(None, spec.fields)]
    return [(key, spec.layout(key)) for key in spec.mux.cases]


LAYOUTS = [(spec, sel, fields) for spec in FRAMES for sel, fields in _cases(spec)]


def _values(fields, selector_name, selector):
    """A strategy for physical values: in range, out of range (saturation), and keep (NaN)."""
    out = {}
    for f in fields:
        if f.name.startswith("_"):
            continue
        if f.name == selector_name:
            out[f.name] = st.just(selector)
        elif f.choices is not None:
            out[f.name] = st.sampled_from(sorted(f.choices))
        elif f.scale == 1:
            span = f.hi - f.lo
            out[f.name] = st.integers(f.lo - span // 4 - 2, f.hi + span // 4 + 2)
        else:
            span = f.maximum - f.minimum
            values = st.floats(f.minimum - span, f.maximum + span, allow_nan=False)
            out[f.name] = st.one_of(values, st.just(math.nan)) if f.keep is not None else values
    return st.fixed_dictionaries(out)


def _same(ours, theirs, f: Field) -> bool:
    if isinstance(theirs, NamedSignalValue):
        if f.keep is not None and theirs.value == f.keep:
            return isinstance(ours, float) and math.isnan(ours)
        return theirs.value == ours
    return theirs == ours


def _clip_for_cantools(values, message):
    """What cantools can be asked to encode: each value clipped to the signal's DBC range,
    NaN as the KEEP choice."""
    out = {}
    for name, v in values.items():
        sig = message.get_signal_by_name(name)
        if isinstance(v, float) and math.isnan(v):
            out[name] = "KEEP"
        elif sig.choices and v in sig.choices:
            out[name] = v
        else:
            out[name] = min(max(v, sig.minimum), sig.maximum)
    return out


@pytest.mark.parametrize("spec,selector,fields", LAYOUTS,
                         ids=[f"{s.name}-{sel}" if sel is not None else s.name
                              for s, sel, _ in LAYOUTS])
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_codec_agrees_with_cantools(spec, selector, fields, data):
    selector_name = spec.mux.selector if spec.mux else None
    values = data.draw(_values(fields, selector_name, selector))
    message = _message(spec)
    by_name = {f.name: f for f in fields}

    ours = spec.encode(**values)
    assert len(ours) == spec.length
    decoded = spec.decode(ours)
    theirs = message.decode(ours, decode_choices=True)
    assert set(theirs) == set(decoded)
    for name, v in decoded.items():
        assert _same(v, theirs[name], by_name[name]), (name, v, theirs[name])

    # the generated positional codec is the same codec
    if spec.mux is None:
        order = [f.name for f in spec.fields if not f.name.startswith("_")]
        assert spec.pack(*[values[n] for n in order]) == ours
        fast = dict(zip(order, spec.unpack(ours)))
        assert all(_same(fast[n], theirs[n], by_name[n]) for n in order)

    # the physical value survives, saturated at the field's limits and quantised to its scale
    for name, v in values.items():
        f = by_name[name]
        got = decoded[name]
        if isinstance(v, float) and math.isnan(v):
            assert math.isnan(got)
        elif f.choices is None:
            clipped = min(max(v, f.minimum), f.maximum)
            assert abs(got - clipped) <= f.scale / 2 * (1 + 1e-9)

    # cantools-encoded bytes (of the saturated values) are our bytes, and decode the same
    encoded = message.encode(_clip_for_cantools(values, message), strict=True)
    assert encoded == ours
    again = spec.decode(encoded)
    assert all(_same(again[n], theirs[n], by_name[n]) for n in again)


def test_every_dbc_message_comes_from_the_table():
    assert DBC.read_text() == dbc.generate(), "run: python -m sea_modules.protocol.dbc"
    for msg in DB.messages:
        spec, address = classify(msg.frame_id)
        assert msg.length == spec.length
        names = {s.name for s in msg.signals}
        table = {f.name for _, fields in _cases(spec) for f in fields if not f.name.startswith("_")}
        assert names == table, msg.name


def test_frame_ids_follow_design_section_2():
    assert NMT.frame_id() == 0x000 and SYNC.frame_id() == 0x080
    assert GROUP_POS.frame_id(0) == 0x100 and FEEDBACK.frame_id(1) == 0x181
    assert POS_CMD.frame_id(127) == 0x27F
    assert classify(0x080)[0] is SYNC and classify(0x081)[0].name == "FAULT"
    assert classify(0x701)[0].name == "HEARTBEAT" and classify(0x400) is None
    assert classify(0x301)[0].name == "IMU_GYRO" and classify(0x385)[0].name == "IMU_ACCEL"
    with pytest.raises(ValueError):
        FEEDBACK.frame_id(0)
    assert classify(0x780)[0].name == "ID_ASSIGN" and classify(0x783) == (ID_RSP, 3)
    short = {"NMT": 2, "SYNC": 1, "ID_ASSIGN": 5, "ID_RSP": 6}
    assert all(spec.length == short.get(spec.name, 8) for spec in FRAMES)


def test_keep_and_saturation_on_the_wire():
    data = GROUP_POS.encode(position_0=math.nan, position_1=100.0, position_2=-100.0,
                            position_3=0.12345)
    assert data[:2] == b"\x00\x80"  # 0x8000 little-endian
    assert data[2:4] == (32767).to_bytes(2, "little", signed=True)
    assert data[4:6] == (-32767).to_bytes(2, "little", signed=True)  # symmetric saturation
    assert GROUP_POS.decode(data)["position_3"] == pytest.approx(0.1234, abs=1e-12)


def test_decoder_rejects_what_a_module_must_drop():
    with pytest.raises(InvalidFrame, match="wrong length"):
        FEEDBACK.decode(bytes(7))
    with pytest.raises(InvalidFrame, match="out of range"):
        NMT.decode(bytes([9, 0]))  # no NMT command 9
    with pytest.raises(InvalidFrame, match="out of range"):
        NMT.decode(bytes([1, 200]))  # node 200
    with pytest.raises(InvalidFrame, match="out of range"):
        FEEDBACK.decode((-32768).to_bytes(2, "little", signed=True) + bytes(6))
    with pytest.raises(ValueError, match="not one of"):
        NMT.encode(command=7, node=0)


def test_candump_log_decodes_with_cantools(tmp_path):
    """A candump -L log of a real run piped through `python -m cantools decode`."""
    mcap = tmp_path / "run.mcap"
    subprocess.run([sys.executable, "-m", "tools.cli", "control", "--sim", "ideal",
                    "--duration", "0.3", "--ramp", "0.1", "--log", str(mcap)], check=True,
                   capture_output=True, timeout=60)
    dump = subprocess.run([sys.executable, "-m", "tools.cli", "log", "candump", str(mcap)],
                          check=True, capture_output=True, text=True, timeout=60).stdout
    lines = dump.splitlines()
    assert len(lines) > 100 and all("#" in line for line in lines)
    out = subprocess.run([sys.executable, "-m", "cantools", "decode", str(DBC)],
                         input=dump, capture_output=True, text=True, timeout=60,
                         check=True).stdout
    for needle in ("FEEDBACK_1(", "torque:", "GROUP_POS_0(", "position_0:", "SYNC(",
                   "HEARTBEAT_18(", "CONFIG_RSP_3(", "watchdog_ms: 50"):
        assert needle in out, needle
    assert "Unknown frame id" not in out


def test_protocol_doc_tables_are_generated_from_the_table():
    from sea_modules.protocol import doc

    assert doc.render(doc.DOC.read_text()) == doc.DOC.read_text(), \
        "run: python -m sea_modules.protocol.doc"


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(["HEARTBEAT", "FAULT", "GROUP_POS", "POS_CMD", "NMT", "ID_ASSIGN"]),
       st.data())
def test_valid_batch_accepts_exactly_what_decode_accepts(name, data):
    """Every frame kind with one layout: choices (HEARTBEAT's state and fault), keep values
    outside the range (GROUP_POS), narrower ranges (POS_CMD). Raw values near the choices and
    bounds as often as anywhere."""
    import sea_modules.protocol as protocol
    spec = getattr(protocol, name)
    rec = np.zeros(data.draw(st.integers(1, 12)), dtype=spec.dtype)
    for f in spec.fields:
        info = np.iinfo(spec.dtype[f.name])
        near = sorted({v for c in ([f.lo, f.hi, f.keep or 0] + sorted(f.choices or []))
                       for v in (c - 1, c, c + 1) if info.min <= v <= info.max})
        rec[f.name] = data.draw(st.lists(st.one_of(st.sampled_from(near),
                                                   st.integers(int(info.min), int(info.max))),
                                         min_size=len(rec), max_size=len(rec)))
    valid = spec.valid_batch(rec)
    for k in range(len(rec)):
        try:
            spec.decode(rec[k:k + 1].tobytes())
            accepted = True
        except InvalidFrame:
            accepted = False
        assert valid[k] == accepted, (name, rec[k])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.binary(min_size=8, max_size=8), min_size=1, max_size=20))
def test_the_batch_codec_agrees_with_the_single_frame_one(payloads):
    """FEEDBACK's batch decode (the driver's hot path) gives what `decode` gives frame by frame,
    and calls valid exactly the frames `decode` accepts."""
    rec = FEEDBACK.unpack_batch(b"".join(payloads), len(payloads))
    valid = FEEDBACK.valid_batch(rec)
    for k, data in enumerate(payloads):
        try:
            one = FEEDBACK.decode(data)
        except InvalidFrame:
            assert not valid[k]
            continue
        assert valid[k]
        for name in ("position", "deflection", "torque", "status", "cycle"):
            f = FEEDBACK.field(name)
            assert rec[name][k] * f.scale == pytest.approx(one[name]) if f.scale != 1 else \
                rec[name][k] == one[name]


def test_head_reads_a_multiplexed_frames_fixed_fields_unchecked():
    data = CONFIG_REQ.encode(op=2, register=0x0014, torque_limit=3.5)
    assert CONFIG_REQ.head(data) == {"op": 2, "register": 0x0014}
    unknown = bytes([9]) + (0x7777).to_bytes(2, "little") + bytes(5)  # decode would refuse it
    assert CONFIG_REQ.head(unknown) == {"op": 9, "register": 0x7777}
    assert FEEDBACK.offset("cycle") == 7 and FEEDBACK.offset("position") == 0


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(*[st.floats(-10.0, 10.0, allow_nan=False)] * 3), min_size=1,
                max_size=20))
def test_the_batch_encoder_agrees_with_the_single_frame_one(values):
    """FEEDBACK's batch encode (the simulated firmware's hot path) writes what `encode` writes
    frame by frame: the same rounding (half to even) and saturation."""
    names = ("position", "deflection", "torque")
    rec = np.zeros(len(values), dtype=FEEDBACK.dtype)
    FEEDBACK.put_physical_batch(rec, names, np.array(values))
    for k, row in enumerate(values):
        one = FEEDBACK.encode(**dict(zip(names, row)))
        assert rec[k].tobytes() == one, (row, rec[k], one)


def test_to_raw_array_keeps_nan_and_saturates_as_clip_does():
    f = GROUP_POS.fields[0]
    v = np.array([0.1, -0.3, np.nan, 1e9, -np.inf, np.inf, 3.21445, -0.00005, 0.00015])
    expected = np.clip(np.rint(v / f.scale), f.lo, f.hi)
    expected[np.isnan(v)] = f.keep
    assert np.array_equal(f.to_raw_array(v), expected.astype(np.int64))
    assert f.to_raw_array(np.array(0.25)).shape == ()
    with pytest.raises(ValueError, match="no keep value"):
        FEEDBACK.field("torque").to_raw_array(np.array([1.0, np.nan]))
    with pytest.raises(ValueError, match="no keep value"):
        FEEDBACK.put_physical_batch(np.zeros(1, dtype=FEEDBACK.dtype),
                                    ("position", "deflection", "torque"),
                                    np.array([[0.0, np.nan, 0.0]]))
