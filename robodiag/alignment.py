"""Cycles shifted in time onto a target motion: the best whole-sample shift, and the shift.

Used wherever cycles are compared sample by sample (statistics on the time-aligned motion) and
where a reference's motion stands in for a missing command. Vectorised over cycles and
samples: every candidate shift at once (FFT cross-correlation), no loop per shift or sample.
"""

from __future__ import annotations

import numpy as np

#: Most samples per cycle the alignment distance is evaluated on.
SHIFT_POINTS = 256


def best_shifts(motion: np.ndarray, target: np.ndarray, max_shift: int) -> np.ndarray:
    """Per cycle, the shift (samples, within ±max_shift) minimising the mean squared distance.

    motion: (cycles, samples, joints); target: (samples, joints). The shift is the correction
    to apply with `shift_cycles` (positive: delay the cycle). The distance is taken on at most
    SHIFT_POINTS evenly spaced samples (smooth motion) and evaluated for every shift at once
    (`shift_distances`); the smallest wins, ties (within a relative 1e-9) go to the smallest
    shift, so identical motions stay where they are.
    """
    n = motion.shape[1]
    max_shift = int(min(max_shift, n // 4))
    if max_shift <= 0:
        return np.zeros(motion.shape[0], dtype=np.int64)
    with np.errstate(invalid="ignore", over="ignore"):  # NaN/inf: stays put, judged later
        err = shift_distances(motion, target, max_shift)  # (cycles, 2 * max_shift + 1)
    shifts = np.arange(-max_shift, max_shift + 1)
    order = np.argsort(np.abs(shifts), kind="stable")  # 0, -1, 1, -2, 2, ...
    ranked = err[:, order]
    floor = np.nanmin(np.where(np.isfinite(ranked), ranked, np.inf), axis=1, keepdims=True)
    scale = float((target**2).mean()) if target.size else 0.0
    tie = floor + 1e-9 * np.abs(floor) + 1e-12 * scale  # FFT rounding is far below this
    return shifts[order][np.argmax(ranked <= tie, axis=1)].astype(np.int64)


def shift_points(n: int, max_shift: int) -> np.ndarray:
    """The samples the alignment distance is taken on (evenly spaced, inside the shifts)."""
    return np.arange(max_shift, n - max_shift, max(1, (n - 2 * max_shift) // SHIFT_POINTS))


#: Cycles transformed at once by `shift_distances` (bounds its temporary memory).
CHUNK_CYCLES = 256


def shift_distances(motion: np.ndarray, target: np.ndarray, max_shift: int) -> np.ndarray:
    """(cycles, 2 max_shift + 1): mean squared distance of each cycle shifted by -S..S.

    For shift s the distance is the mean over the points p and joints j of
    (motion[c, p - s, j] - target[p, j])**2. Its cross term is one correlation per cycle,
    computed for every shift at once by FFT (the target kept only at the points); the
    squared term is a sum over strided views. Vectorised over cycles, chunked.
    """
    from scipy import fft

    cycles, n, joints = motion.shape
    points = shift_points(n, max_shift)
    stride = int(points[1] - points[0]) if points.size > 1 else 1
    width = 2 * max_shift + 1
    lo = int(points[0]) - max_shift
    span = int(points[-1]) + max_shift + 1 - lo
    size = fft.next_fast_len(span, real=True)
    goal = np.zeros((joints, size))
    goal[:, points - points[0]] = target[points].T
    goal_f = np.conj(fft.rfft(goal, axis=1))  # (joints, freq)
    goal_sq = float((target[points] ** 2).sum())
    count = points.size * joints
    blocks = -(-(width + stride * points.size) // stride)  # whole strides covering every lag
    out = np.empty((cycles, width))
    buf = np.zeros((min(cycles, CHUNK_CYCLES), joints, size))
    for c0 in range(0, cycles, CHUNK_CYCLES):
        band = motion[c0 : c0 + CHUNK_CYCLES, lo : lo + span]
        k = band.shape[0]
        buf[:k, :, :span] = band.transpose(0, 2, 1)
        spec = fft.rfft(buf[:k], axis=2)  # (chunk, joints, freq)
        spec *= goal_f
        cross = fft.irfft(spec.sum(axis=1), size, axis=1)[:, :width]
        # sum of squares at points u, u + stride, ...: windowed sums over whole strides
        power = np.zeros((k, blocks * stride))
        power[:, :span] = (buf[:k, :, :span] ** 2).sum(axis=1)
        acc = np.zeros((k, blocks + 1, stride))
        np.cumsum(power.reshape(k, blocks, stride), axis=1, out=acc[:, 1:])
        lag = np.arange(width)
        a, b = lag // stride, lag % stride
        squares = acc[:, a + points.size, b] - acc[:, a, b]
        # column u is the shift s = max_shift - u
        out[c0 : c0 + k] = ((squares - 2.0 * cross + goal_sq) / count)[:, ::-1]
    return np.maximum(out, 0.0)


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
