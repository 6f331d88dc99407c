"""Vectorised run and window primitives for run rules (no Python loop per point).

Every function works along the last axis of a boolean array of any shape.
"""

from __future__ import annotations

import numpy as np


def run_length(cond: np.ndarray) -> np.ndarray:
    """Length of the run of True values ending at each position (0 where False)."""
    cond = np.asarray(cond, dtype=bool)
    idx = np.arange(cond.shape[-1], dtype=np.int64)
    last_false = np.where(cond, np.int64(-1), idx)
    np.maximum.accumulate(last_false, axis=-1, out=last_false)
    return idx - last_false


def window_count(cond: np.ndarray, m: int) -> np.ndarray:
    """Number of True values among the last `m` positions (fewer at the start)."""
    cond = np.asarray(cond, dtype=bool)
    csum = np.cumsum(cond, axis=-1, dtype=np.int32)
    if m >= cond.shape[-1]:
        return csum
    out = csum.copy()
    out[..., m:] -= csum[..., :-m]
    return out


def shift_right(cond: np.ndarray, k: int, fill: bool = False) -> np.ndarray:
    """`cond` delayed by `k` positions along the last axis (`fill` at the start)."""
    out = np.full(cond.shape, fill, dtype=bool)
    if k < cond.shape[-1]:
        out[..., k:] = cond[..., : cond.shape[-1] - k]
    return out
