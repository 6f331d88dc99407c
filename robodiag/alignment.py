"""Cycles shifted in time onto a target motion: the best whole-sample shift, and the shift.

Used wherever cycles are compared sample by sample (statistics on the time-aligned motion) and
where a reference's motion stands in for a missing command. Vectorised over cycles and
samples: one pass per candidate shift, coarse to fine.
"""

from __future__ import annotations

import numpy as np

#: Most samples per cycle the alignment distance is evaluated on.
SHIFT_POINTS = 256


def best_shifts(motion: np.ndarray, target: np.ndarray, max_shift: int) -> np.ndarray:
    """Per cycle, the shift (samples, within ±max_shift) minimising the mean squared distance.

    motion: (cycles, samples, joints); target: (samples, joints). The shift is the correction
    to apply with `shift_cycles` (positive: delay the cycle). Coarse to fine: shifts on a grid
    of about 11, then every shift around the best; the distance is taken on at most
    SHIFT_POINTS evenly spaced samples (smooth motion). Ties go to the smallest shift, so
    identical motions stay where they are.
    """
    n = motion.shape[1]
    max_shift = int(min(max_shift, n // 4))
    if max_shift <= 0:
        return np.zeros(motion.shape[0], dtype=np.int64)
    step = max(1, max_shift // 5)
    points = np.arange(max_shift, n - max_shift, max(1, (n - 2 * max_shift) // SHIFT_POINTS))
    goal = target[points]
    cycles = np.arange(motion.shape[0])

    def err(s: np.ndarray) -> np.ndarray:  # per cycle, its own shift s
        idx = points[None, :] - s[:, None]
        return ((motion[cycles[:, None], idx] - goal[None]) ** 2).mean(axis=(1, 2))

    def search(candidates: list[int], centre: np.ndarray) -> np.ndarray:
        best = np.full(motion.shape[0], np.inf)
        shift = centre.copy()
        for d in sorted(candidates, key=abs):
            s = np.clip(centre + d, -max_shift, max_shift)
            e = err(s)
            better = e < best * (1.0 - 1e-9)
            best = np.where(better, e, best)
            shift = np.where(better, s, shift)
        return shift

    zero = np.zeros(motion.shape[0], dtype=np.int64)
    coarse = search(list(range(-max_shift, max_shift + 1, step)) + [0], zero)
    return search(list(range(-step + 1, step)), coarse) if step > 1 else coarse


def shift_cycles(data: np.ndarray, shifts: np.ndarray) -> np.ndarray:
    """Each cycle of `data` (cycles, samples, channels) delayed by its shift, ends held."""
    if not np.any(shifts):
        return data
    n = data.shape[1]
    out = np.empty_like(data)
    for c, s in enumerate(np.clip(shifts, -(n - 1), n - 1).tolist()):  # slices, no temporaries
        if s >= 0:
            out[c, s:] = data[c, : n - s]
            out[c, :s] = data[c, 0]
        else:
            out[c, :s] = data[c, -s:]
            out[c, s:] = data[c, -1]
    return out
