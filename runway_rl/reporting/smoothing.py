"""Exponential smoothing of learning curves (the paper smooths with 0.9; 0.99 for swarms)."""

from __future__ import annotations

import numpy as np


def ema(values, weight: float = 0.9) -> np.ndarray:
    """s_0 = v_0, s_t = weight·s_{t−1} + (1 − weight)·v_t; NaNs carry the last value."""
    v = np.asarray(values, dtype=float)
    out = np.empty_like(v)
    last = np.nan
    for i, x in enumerate(v):
        if np.isnan(x):
            out[i] = last
            continue
        last = x if np.isnan(last) else weight * last + (1 - weight) * x
        out[i] = last
    return out
