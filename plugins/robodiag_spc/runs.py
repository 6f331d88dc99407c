"""Vectorised run and window primitives for run rules (no Python loop per point).

Every function works along the last axis of a boolean array of any shape. Short windows use
shifted boolean/integer passes (about log2(k) passes for a run of k, m passes for a window
of m), long ones cumulative sums.
"""

from __future__ import annotations

import numpy as np

SHORT_WINDOW = 32


def window_count(cond: np.ndarray, m: int) -> np.ndarray:
    """Number of True values among the last `m` positions (fewer at the start)."""
    cond = np.asarray(cond, dtype=bool)
    n = cond.shape[-1]
    if m <= SHORT_WINDOW:
        out = cond.astype(np.int8)
        src = cond.view(np.int8)
        for lag in range(1, min(m, n)):
            out[..., lag:] += src[..., : n - lag]
        return out
    csum = np.cumsum(cond, axis=-1, dtype=np.int32)
    if m >= n:
        return csum
    out = csum.copy()
    out[..., m:] -= csum[..., :-m]
    return out


def in_a_row(cond: np.ndarray, k: int) -> np.ndarray:
    """True where `cond` held at this position and the `k` − 1 before it (run length >= k)."""
    cond = np.asarray(cond, dtype=bool)
    n = cond.shape[-1]
    result: np.ndarray | None = None
    width = 0  # window covered by `result`
    block, block_width = cond, 1  # `block`: all True over the last `block_width` positions
    while k:
        if k & 1:
            if result is None:
                result, width = block.copy(), block_width
            else:
                if width < n:
                    result[..., width:] &= block[..., : n - width]
                result[..., : min(width, n)] = False
                width += block_width
        k >>= 1
        if k:
            doubled = block.copy()
            if block_width < n:
                doubled[..., block_width:] &= block[..., : n - block_width]
            doubled[..., : min(block_width, n)] = False
            block, block_width = doubled, 2 * block_width
    return result if result is not None else np.ones(cond.shape, dtype=bool)
