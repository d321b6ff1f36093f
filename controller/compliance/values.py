"""Per-parameter constants given as one value for all or one value each."""

from __future__ import annotations

import numpy as np


def per_param(name: str, value, n: int) -> np.ndarray:
    """`value` as a finite (n,) array; a scalar applies to every parameter."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape != (n,):
        raise ValueError(f"{name}: give one value or {n}, not {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr.copy()
