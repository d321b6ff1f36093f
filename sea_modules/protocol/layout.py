"""Field and frame layout types, and the codecs generated from them.

A `FrameSpec` lists its fields in wire order (little-endian, packed). From that one list we build
a `struct.Struct` for single frames, a numpy structured dtype for batches of frames, and the DBC
(see `dbc.py`), so the layout is written once.

Physical <-> raw: raw = round_half_even(value / scale), saturated to [minimum, maximum]; this is
the same rounding cantools uses, so both sides agree bit for bit. NaN encodes as the field's `keep`
sentinel where it has one (GROUP_POS's 0x8000) and decodes back to NaN.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .constants import MAX_NODE
from .validity import batch_check

TYPES: dict[str, tuple[str, int, int]] = {
    # name: (struct code, raw min, raw max)
    "u8": ("B", 0, 0xFF),
    "u16": ("H", 0, 0xFFFF),
    "u32": ("I", 0, 0xFFFFFFFF),
    "i16": ("h", -0x8000, 0x7FFF),
    "i32": ("i", -0x80000000, 0x7FFFFFFF),
}


class InvalidFrame(ValueError):
    """A frame that must be dropped: wrong length, unknown id, or a value out of range."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


@dataclass(frozen=True)
class Field:
    """One field of a frame. `minimum`/`maximum` are raw limits; None means the type's range,
    except that signed fields are symmetric (-max..max) so the most negative code is free for
    a sentinel and saturation is symmetric."""

    name: str
    type: str
    scale: float = 1.0
    unit: str = ""
    comment: str = ""
    raw_min: int | None = None
    raw_max: int | None = None
    choices: Mapping[int, str] | None = None
    keep: int | None = None  # raw sentinel meaning "keep the previous value" (decodes to NaN)

    @property
    def lo(self) -> int:
        if self.raw_min is not None:
            return self.raw_min
        tmin, tmax = TYPES[self.type][1:]
        return -tmax if tmin < 0 else 0

    @property
    def hi(self) -> int:
        return self.raw_max if self.raw_max is not None else TYPES[self.type][2]

    @property
    def is_int(self) -> bool:
        return self.scale == 1

    @property
    def minimum(self) -> float:
        return self.lo * self.scale

    @property
    def maximum(self) -> float:
        return self.hi * self.scale

    def to_raw(self, value: float) -> int:
        """Physical value -> raw integer, saturating; NaN -> keep sentinel (or error)."""
        if value is None or (isinstance(value, float) and math.isnan(value)):
            if self.keep is None:
                raise ValueError(f"field {self.name!r} has no keep value; got {value!r}")
            return self.keep
        if self.choices is not None:
            raw = int(value)
            if raw != value or raw not in self.choices:
                raise ValueError(
                    f"field {self.name!r}: {value!r} is not one of {sorted(self.choices)}"
                )
            return raw
        raw = round(value / self.scale) if self.scale != 1.0 else round(value)
        return min(max(raw, self.lo), self.hi)

    def to_physical(self, raw: int) -> float | int:
        if self.keep is not None and raw == self.keep:
            return math.nan
        if self.is_int:
            return raw
        return raw * self.scale

    def to_raw_array(self, values: np.ndarray) -> np.ndarray:
        """Vectorised `to_raw` for numeric fields (NaN -> keep where the field has one)."""
        v = np.asarray(values, dtype=float)
        raw = _to_raw(v.reshape(-1, 1), (self,), self.scale, self.lo, self.hi)
        return raw.reshape(v.shape).astype(np.int64)

    def valid(self, raw: int) -> bool:
        if self.keep is not None and raw == self.keep:
            return True
        if self.choices is not None:
            return raw in self.choices
        return self.lo <= raw <= self.hi


def _to_raw(v: np.ndarray, fields, scale, lo, hi) -> np.ndarray:
    """Raw values (as floats) of v, shape (n, k), column j in `fields[j]`'s encoding: scaled,
    rounded and saturated as np.clip does, without its wrapper's cost; NaN -> the field's keep
    value."""
    raw = np.minimum(np.maximum(np.rint(v / scale), lo), hi)
    nan = np.isnan(v)
    if np.count_nonzero(nan):  # every cycle: count_nonzero is a quarter of .any()'s cost
        for j, f in enumerate(fields):
            if nan[:, j].any():
                if f.keep is None:
                    raise ValueError(f"field {f.name!r} has no keep value; got NaN")
                raw[nan[:, j], j] = f.keep
    return raw


def pad(nbytes: int) -> Field:
    """Reserved bytes: sent as zero, ignored on receipt."""
    return Field(f"_reserved{nbytes}", {1: "u8", 2: "u16", 4: "u32"}[nbytes], raw_min=0, raw_max=0)


def _size(fields: tuple[Field, ...]) -> int:
    return struct.calcsize("<" + "".join(TYPES[f.type][0] for f in fields))


@dataclass(frozen=True)
class Mux:
    """A multiplexed tail: the value of `selector` (one of the frame's fields) picks which
    field list follows it (TELEMETRY pages, CONFIG registers)."""

    selector: str
    cases: Mapping[int, tuple[Field, ...]]
    default: tuple[Field, ...] | None = None  # layout for selectors not in `cases`


@dataclass(frozen=True, repr=False)
class FrameSpec:
    """A frame kind of protocol v1. Id = function << 7 | node (docs/protocol.md, "Bus and ids")."""

    name: str
    function: int
    sender: str  # "host" or "module"
    addressing: str  # "fixed" (node 0 only), "node" (1..127), "group" (0..31, GROUP_POS)
    fields: tuple[Field, ...]
    comment: str = ""
    mux: Mux | None = None
    length: int = 8
    _structs: dict = field(default_factory=dict, compare=False, repr=False)

    def __repr__(self) -> str:
        return f"<FrameSpec {self.name} 0x{self.base_id:03X}>"

    def __post_init__(self) -> None:
        head = "<" + "".join(TYPES[f.type][0] for f in self.fields)
        self._structs["head"] = struct.Struct(head)
        if self.mux is None:
            if self._structs["head"].size != self.length:
                raise ValueError(f"{self.name}: fields pack to {self._structs['head'].size} bytes")
            return
        self._structs["sel"] = [f.name for f in self.fields].index(self.mux.selector)
        tails = dict(self.mux.cases)
        if self.mux.default is not None:
            tails[None] = self.mux.default
        for key, tail in tails.items():
            s = struct.Struct(head + "".join(TYPES[f.type][0] for f in tail))
            if s.size != self.length:
                raise ValueError(f"{self.name} case {key}: packs to {s.size} bytes")
            self._structs[key] = s

    def field(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"{self.name} has no field {name!r}")

    # --- ids ---------------------------------------------------------------------------------
    @property
    def base_id(self) -> int:
        return self.function << 7

    def frame_id(self, node: int = 0) -> int:
        limit = {"fixed": 0, "node": MAX_NODE, "group": 31}[self.addressing]
        lo = 1 if self.addressing == "node" else 0
        if not lo <= node <= limit:
            raise ValueError(f"{self.name}: address {node} outside {lo}..{limit}")
        return self.base_id | node

    # --- field lists -------------------------------------------------------------------------
    def layout(self, selector: int | None = None) -> tuple[Field, ...]:
        if self.mux is None:
            return self.fields
        if selector in self.mux.cases:
            return self.fields + self.mux.cases[selector]
        if self.mux.default is not None:
            return self.fields + self.mux.default
        raise InvalidFrame("out of range", f"{self.name}: {self.mux.selector}={selector}")

    def _struct(self, selector: int | None) -> struct.Struct:
        if self.mux is None:
            return self._structs["head"]
        return self._structs[selector if selector in self.mux.cases else None]

    # --- single-frame codec ------------------------------------------------------------------
    def encode(self, **values: float) -> bytes:
        """Physical values -> payload. Missing fields encode as 0 (or their keep value)."""
        selector = values.get(self.mux.selector) if self.mux else None
        fields = self.layout(selector)
        unknown = set(values) - {f.name for f in fields}
        if unknown:
            raise ValueError(f"{self.name}: unknown field(s) {sorted(unknown)}")
        raws = [
            f.to_raw(values[f.name]) if f.name in values else (0 if f.keep is None else f.keep)
            for f in fields
        ]
        return self._struct(selector).pack(*raws)

    def decode_raw(self, data: bytes) -> tuple[tuple[Field, ...], tuple[int, ...]]:
        """Payload -> (fields, raw values); raises InvalidFrame on length or range errors."""
        if len(data) != self.length:
            raise InvalidFrame("wrong length", f"{self.name} needs {self.length}, got {len(data)}")
        selector = None
        if self.mux is not None:
            selector = self._structs["head"].unpack_from(data)[self._structs["sel"]]
        fields = self.layout(selector)
        raws = self._struct(selector).unpack(data)
        for f, r in zip(fields, raws):
            if not f.valid(r) and not f.name.startswith("_reserved"):
                raise InvalidFrame("out of range", f"{self.name}.{f.name} raw {r}")
        return fields, raws

    def decode(self, data: bytes) -> dict[str, float | int]:
        """Payload -> physical values by field name (reserved bytes left out)."""
        fields, raws = self.decode_raw(data)
        return {
            f.name: f.to_physical(r) for f, r in zip(fields, raws) if not f.name.startswith("_")
        }

    # --- generated positional codecs (non-multiplexed frames) --------------------------------
    def _generated(self, which: str):
        if which not in self._structs:
            self._structs["pack"], self._structs["unpack"] = _generate_codec(self)
        return self._structs[which]

    @property
    def pack(self):
        """`pack(*values)`: physical values in field order (reserved fields left out) -> bytes.
        Generated from the table as straight-line code: same rounding and saturation as
        `encode` (choice fields are not checked), about 17 times faster than cantools' encode
        (BENCHMARKS.md)."""
        return self._generated("pack")

    @property
    def unpack(self):
        """`unpack(data)` -> tuple of physical values in field order, no range checks (use
        `decode` where a frame must be validated). Assumes len(data) == length."""
        return self._generated("unpack")

    def offset(self, name: str) -> int:
        """The byte at which field `name` starts (fixed fields only)."""
        at = 0
        for f in self.fields:
            if f.name == name:
                return at
            at += struct.calcsize("<" + TYPES[f.type][0])
        raise KeyError(f"{self.name} has no field {name!r}")

    def head(self, data: bytes) -> dict[str, int]:
        """The raw values of a multiplexed frame's fixed fields (the selector and those before
        it), unchecked: a module answers an unknown register with a status, it does not drop
        the frame. Assumes len(data) == length."""
        return dict(zip((f.name for f in self.fields), self._structs["head"].unpack_from(data)))

    # --- batch codec (numpy), for the hot path -----------------------------------------------
    @property
    def dtype(self) -> np.dtype:
        if self.mux is not None:
            raise TypeError(f"{self.name} is multiplexed; it has no single dtype")
        if "dtype" not in self._structs:  # built once: the batch codec asks for it every cycle
            self._structs["dtype"] = np.dtype([(f.name, "<" + np.dtype(TYPES[f.type][0]).str[1:])
                                               for f in self.fields])
        return self._structs["dtype"]

    def unpack_batch(self, raw: bytes, n: int) -> np.ndarray:
        """n payloads laid end to end -> a structured array of their raw values, one pass."""
        return np.frombuffer(raw, dtype=self.dtype, count=n)

    def physical_batch(self, records: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
        """(n, len(names)) physical values of fields of one type laid out one after another
        (FEEDBACK's position, deflection, torque), read through one view of the records."""
        t, start, scale = self._batch_layout(names)
        view = np.ndarray((len(records), len(names)), dtype=t, buffer=records, offset=start,
                          strides=(records.itemsize, t.itemsize))
        return view * scale

    def _batch_layout(self, names: tuple[str, ...]):
        """(type, first byte, scales) of fields of one type laid out one after another."""
        key = ("physical", names)
        if key not in self._structs:
            t = np.dtype(self.dtype[names[0]])
            start = self.offset(names[0])
            if any(np.dtype(self.dtype[n]) != t or self.offset(n) != start + k * t.itemsize
                   for k, n in enumerate(names)):
                raise ValueError(f"{self.name}: {names} are not consecutive fields of one type")
            self._structs[key] = (t, start, np.array([self.field(n).scale for n in names]))
        return self._structs[key]

    def put_physical_batch(self, records: np.ndarray, names: tuple[str, ...],
                           values: np.ndarray) -> None:
        """`physical_batch` the other way: write (n, len(names)) physical values into those
        fields of n records, in one pass (`Field.to_raw_array`'s rounding, saturation and
        keep)."""
        t, start, scale = self._batch_layout(names)
        fields = [self.field(n) for n in names]
        key = ("bounds", names)
        if key not in self._structs:
            self._structs[key] = (np.array([f.lo for f in fields]),
                                  np.array([f.hi for f in fields]))
        lo, hi = self._structs[key]
        view = np.ndarray((len(records), len(names)), dtype=t, buffer=records, offset=start,
                          strides=(records.itemsize, t.itemsize))
        view[...] = _to_raw(np.asarray(values, dtype=float), fields, scale, lo, hi)

    def valid_batch(self, records: np.ndarray) -> np.ndarray:
        """Which of `unpack_batch`'s records `decode` would accept: `Field.valid` for every
        field, in numpy (only the bounds narrower than their type's are compared)."""
        if "checks" not in self._structs:
            self._structs["checks"] = [
                (f.name, check) for f in self.fields if not f.name.startswith("_reserved")
                for check in [batch_check(f, self.dtype[f.name])] if check is not None]
        ok = np.ones(len(records), dtype=bool)
        for name, check in self._structs["checks"]:
            ok &= check(records[name])
        return ok


def _generate_codec(spec: FrameSpec):
    """Compile straight-line pack/unpack functions for one frame kind (like namedtuple does)."""
    if spec.mux is not None:
        raise TypeError(f"{spec.name} is multiplexed: use encode/decode")
    args, raws, names, outs, body = [], [], [], [], []
    for k, f in enumerate(spec.fields):
        names.append(f"r{k}")
        if f.name.startswith("_reserved"):
            raws.append("0")
            outs.append(None)
            continue
        args.append(f"r{k}")
        raws.append(f"r{k}")
        if not (f.choices is not None or f.scale == 1):
            # division, not multiplication by 1/scale: bit-identical to cantools' rounding
            if f.keep is None:
                body.append(f"    r{k} = _round(r{k} / {f.scale!r})")
            else:
                body.append(f"    r{k} = {f.keep} if r{k} != r{k} else _round(r{k} / {f.scale!r})")
        low = f"r{k} < {f.lo}" if f.keep is None else f"{f.keep} != r{k} < {f.lo}"
        body += [f"    if r{k} > {f.hi}: r{k} = {f.hi}", f"    elif {low}: r{k} = {f.lo}"]
        if f.scale == 1:
            outs.append(f"r{k}")
        elif f.keep is not None:
            outs.append(f"(_nan if r{k} == {f.keep} else r{k} * {f.scale!r})")
        else:
            outs.append(f"r{k} * {f.scale!r}")
    src = (f"def pack({', '.join(args)}):\n" + "\n".join(body) +
           f"\n    return _pack({', '.join(raws)})\n\n"
           f"def unpack(data):\n    {', '.join(names)}, = _unpack(data)\n"
           f"    return ({', '.join(o for o in outs if o is not None)},)\n")
    s = spec._structs["head"]
    ns = {"_pack": s.pack, "_unpack": s.unpack, "_round": round, "_nan": math.nan}
    exec(compile(src, f"<codec {spec.name}>", "exec"), ns)
    ns["pack"].__doc__ = f"{spec.name}: ({', '.join(f.name for f in spec.fields)}) -> bytes"
    return ns["pack"], ns["unpack"]

