"""Small dense linear algebra shared by the controller's integrators and the simulator."""

from __future__ import annotations

import numpy as np


def expm_batch(m: np.ndarray) -> np.ndarray:
    """Matrix exponential of a batch (..., n, n) by scaling and squaring with a Taylor series
    (the matrices here are small and well conditioned)."""
    norm = np.abs(m).sum(axis=-1).max()
    s = max(0, int(np.ceil(np.log2(norm))) + 1) if norm > 0 else 0
    a = m / (2.0 ** s)
    eye = np.broadcast_to(np.eye(m.shape[-1]), m.shape)
    term, out = eye.copy(), eye.copy()
    for k in range(1, 14):
        term = term @ a / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out
