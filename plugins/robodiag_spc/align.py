"""Compare like with like: cycles aligned in time to the reference's motion, and motion checks.

The motion is the commanded joint angles (``q_cmd``), else the measured ones (``q_fb``). Each
cycle is shifted by the whole number of samples (within ``max_shift``) that brings its motion
closest to the reference's mean motion; ends are held. With a bounded time warp (`warp_align`)
each cycle is also scaled in time about its start, by at most a given share, so that a cycle
recorded at a slightly different speed is compared at the reference's pace. After alignment a
cycle whose duration or path differs from the reference's beyond the tolerances is not judged:
its motion differs.
Vectorised over cycles and samples; every candidate shift at once (FFT cross-correlation).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robodiag.alignment import best_shifts, shift_cycles
from robodiag.recording import Recording

__all__ = ["align", "best_shifts", "check_motion", "reference_motion", "shift_cycles",
           "warp_align"]

MOTION_KINDS = ("q_cmd", "q_fb")


def motion_kind(rec: Recording) -> str | None:
    """The channel kind of the motion: commanded angles, else measured ones, else None."""
    for kind in MOTION_KINDS:
        if rec.of_kind(kind):
            return kind
    return None


def align(rec: Recording, target: np.ndarray, kind: str, max_shift: int
          ) -> tuple[Recording, np.ndarray]:
    """`rec` with its cycles aligned to `target` (samples, joints of `kind`) and the shifts."""
    motion = motion_view(rec, kind)
    shifts = best_shifts(motion, target, max_shift)
    if not shifts.any():
        return rec, shifts
    from dataclasses import replace

    return replace(rec, data=shift_cycles(rec.data, shifts)), shifts


#: Time scales of the coarse grid of `warp_align` (then as many again around each best one).
COARSE_SCALES = 21


def warp_scales(n_samples: int, warp: float, points: int = COARSE_SCALES) -> np.ndarray:
    """The coarse grid of time scales within ±`warp` (at most `points`, no finer than one
    sample of drift over the cycle), sorted from 1 outwards (ties go to the least warp)."""
    half = int(min(np.ceil(warp * max(n_samples - 1, 1)), (points - 1) // 2))
    grid = 1.0 + np.linspace(-warp, warp, 2 * half + 1)
    return grid[np.argsort(np.abs(grid - 1.0), kind="stable")]


def _resample_at(data: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Each cycle of `data` (cycles, samples, channels) read at instants scale_c * t (linear
    interpolation, the last sample held beyond the end)."""
    n = data.shape[1]
    pos = np.minimum(np.asarray(scale, dtype=np.float64)[:, None] * np.arange(n), n - 1.0)
    left = np.floor(pos).astype(np.int64)
    right = np.minimum(left + 1, n - 1)
    w = (pos - left)[..., None]
    a = np.take_along_axis(data, left[..., None], axis=1)
    b = np.take_along_axis(data, right[..., None], axis=1)
    return a + (b - a) * w


def warp_align(rec: Recording, target: np.ndarray, kind: str, max_shift: int, warp: float
               ) -> tuple[Recording, np.ndarray, np.ndarray]:
    """`rec` with each cycle scaled in time (within 1 ± `warp`) and shifted onto `target`.

    Coarse to fine: the scales of `warp_scales`, then steps of about one sample of drift
    around each cycle's best, each scale with its best shift (`best_shifts`); a cycle keeps
    the pair of least distance (ties: the least warp, then the smallest shift). Vectorised over
    cycles, samples and shifts; one pass per candidate scale, at most 2 x COARSE_SCALES.
    Returns the aligned recording, the shifts and the scales (a scale below 1 means the cycle
    ran faster than the reference).
    """
    motion = motion_view(rec, kind)
    cycles, n = motion.shape[:2]
    coarse = warp_scales(n, warp)
    best = np.full(cycles, np.inf)
    scale = np.ones(cycles)
    shift = np.zeros(cycles, dtype=np.int64)

    def attempt(a: np.ndarray) -> None:
        nonlocal best, scale, shift
        warped = _resample_at(motion, a)
        s = best_shifts(warped, target, max_shift)
        err = _distance(shift_cycles(warped, s), target)
        better = err < best * (1.0 - 1e-9)
        best, scale, shift = (np.where(better, err, best), np.where(better, a, scale),
                              np.where(better, s, shift))

    with np.errstate(invalid="ignore", over="ignore"):  # NaN/inf: judged (and named) later
        for a in coarse:
            attempt(np.full(cycles, a))
        step = 2.0 * warp / max(coarse.size - 1, 1)
        fine = max(1.0 / max(n - 1, 1), step / COARSE_SCALES)
        if coarse.size > 1 and fine < step:
            centre = scale.copy()
            for k in range(1, int(np.ceil(step / fine))):
                for sign in (-1.0, 1.0):
                    attempt(np.clip(centre + sign * k * fine, 1.0 - warp, 1.0 + warp))
        data = _resample_at(rec.data, scale)
    from dataclasses import replace

    return replace(rec, data=shift_cycles(data, shift)), shift, scale


def _distance(motion: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Per cycle, the mean squared distance of `motion` from `target` (all samples)."""
    return ((motion - target) ** 2).mean(axis=(1, 2))


def motion_view(rec: Recording, kind: str) -> np.ndarray:
    """``rec.stack(kind)``, as a view (no copy) when the channels are evenly spaced."""
    cols = [rec.index(c.name) for c in rec.of_kind(kind)]
    steps = np.diff(cols)
    if len(cols) > 1 and (steps == steps[0]).all() and steps[0] > 0:
        return rec.data[:, :, cols[0] : cols[-1] + 1 : int(steps[0])]
    return rec.stack(kind)


def reference_motion(rec: Recording, kind: str, max_shift: int,
                     rounds: int = 2) -> tuple[Recording, np.ndarray]:
    """The reference aligned among itself and its mean motion (to the mean, `rounds` times)."""
    target = rec.stack(kind)[0]
    aligned = rec
    for _ in range(rounds):
        aligned, _ = align(rec, target, kind, max_shift)
        target = aligned.stack(kind).mean(axis=0)
    return aligned, target


@dataclass(frozen=True)
class MotionCheck:
    """Per cycle: duration ratio and path distance from the reference's motion, and verdicts."""

    duration: np.ndarray  # s
    path: np.ndarray  # RMS distance / RMS travel of the reference
    differs: np.ndarray  # bool
    reasons: list[str]

    def summary(self, rec: Recording) -> list[dict[str, Any]]:
        runs = np.asarray(rec.labels.get("run", np.arange(rec.n_cycles))).astype(str)
        return [{"cycle": int(c), "run": str(runs[c]), "why": self.reasons[c],
                 "duration_s": round(float(self.duration[c]), 4),
                 "path_distance": round(float(self.path[c]), 4)}
                for c in np.flatnonzero(self.differs)]


def durations(rec: Recording) -> np.ndarray:
    """Each cycle's duration before trimming (``cycle_s`` of a cut log), else the common one."""
    if "cycle_s" in rec.labels:
        return np.asarray(rec.labels["cycle_s"], dtype=np.float64)
    return np.full(rec.n_cycles, rec.n_samples * rec.sample_time)


def check_motion(rec: Recording, target: np.ndarray, kind: str, ref_duration: float,
                 duration_tolerance: float, path_tolerance: float,
                 scales: np.ndarray | None = None) -> MotionCheck:
    """Which cycles follow the reference's motion (after alignment), with the measures.

    With `scales` (a time warp) the duration compared is the warped one, duration / scale.
    """
    motion = rec.stack(kind)
    travel = np.sqrt(((target - target.mean(axis=0)) ** 2).mean())
    travel = travel if travel > 0 else 1.0
    path = np.sqrt(((motion - target) ** 2).mean(axis=(1, 2))) / travel
    dur = durations(rec) if scales is None else durations(rec) / np.asarray(scales)
    ratio = np.abs(dur / ref_duration - 1.0) if ref_duration > 0 else np.zeros(rec.n_cycles)
    slow = ratio > duration_tolerance
    off = path > path_tolerance
    reasons = []
    for c in range(rec.n_cycles):
        why = []
        if slow[c]:
            why.append(f"duration {dur[c]:.3g} s{' (time-warped)' if scales is not None else ''}"
                       f" against the reference's {ref_duration:.3g} s "
                       f"(tolerance {100 * duration_tolerance:g} %)")
        if off[c]:
            why.append(f"path distance {path[c]:.3g} of the travel (tolerance "
                       f"{path_tolerance:g})")
        reasons.append("; ".join(why))
    return MotionCheck(dur, path, slow | off, reasons)
