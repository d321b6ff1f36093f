"""`Field.valid` over numpy arrays of raw values (sea_modules.protocol.layout's
`FrameSpec.valid_batch`, the driver's hot path): the same verdict, frame by frame, as `decode`."""

from __future__ import annotations

from collections.abc import Callable, Collection
from typing import Protocol

import numpy as np


class Limits(Protocol):
    """What of a field the check reads (layout.Field has it): its range, choices and keep."""
    @property
    def lo(self) -> int: ...
    @property
    def hi(self) -> int: ...
    @property
    def choices(self) -> Collection[int] | None: ...
    @property
    def keep(self) -> int | None: ...


def batch_check(f: Limits, dtype: np.dtype) -> Callable[[np.ndarray], np.ndarray] | None:
    """`Field.valid` over an array of raw values of `dtype`, or None where every value passes."""
    info = np.iinfo(dtype)
    if f.choices is not None:  # a choice or the keep value, whatever the range says
        allowed = sorted(set(f.choices) | ({f.keep} if f.keep is not None else set()))
        if info.min == 0 and info.max < 1 << 16:  # a table over the whole type (u8, u16)
            table = np.zeros(info.max + 1, dtype=bool)
            table[allowed] = True
            return table.__getitem__
        values = np.array(allowed)
        return lambda v: np.isin(v, values)
    lo, hi, keep = f.lo, f.hi, f.keep
    checks = ([lambda v: v >= lo] if lo > info.min else []) + \
        ([lambda v: v <= hi] if hi < info.max else [])
    if not checks:
        return None
    in_range = checks[0] if len(checks) == 1 else (lambda v: (v >= lo) & (v <= hi))
    if keep is not None and not lo <= keep <= hi:
        return lambda v: in_range(v) | (v == keep)
    return in_range
