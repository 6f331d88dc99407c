"""Sensor plausibility checks, run before reasoning so that FPDE works on a correct scenario."""

from __future__ import annotations

import numpy as np

from robodiag.errors import ConfigError
from robodiag.registry import component
from robodiag_fpde.checks import check_range

#: Reason bits of a sensor fault, in bit order.
REASONS = ("nan", "range", "stuck", "inconsistent", "camera")
DEFAULT_RANGES = {
    "q_fb": [-6.3, 6.3],
    "qd_fb": [-20.0, 20.0],
    "ee_pos": [-5.0, 5.0],
    "ee_vel": [-20.0, 20.0],
}
DEFAULT_TOLERANCE = {"q_fb": 0.01, "ee_pos": 0.005}


def reason_text(mask: int) -> str:
    """Human text of a reason bit mask (``stuck, inconsistent``)."""
    return ", ".join(r for b, r in enumerate(REASONS) if mask & (1 << b))


def cumulative_trapezoid(vel: np.ndarray, dt: float) -> np.ndarray:
    """Trapezoidal integral of (C, S, ...) samples along axis 1, starting at 0."""
    inc = 0.5 * (vel[:, 1:] + vel[:, :-1]) * dt
    return np.concatenate([np.zeros_like(vel[:, :1]), np.cumsum(inc, axis=1)], axis=1)


def _maybe_flat(x: np.ndarray, window: int, tolerance: float) -> np.ndarray:
    """(C, S, K) False where the `window` samples about a sample of `x` (C, S, K) surely
    spread over more than `tolerance`: two neighbours inside it differ by more (checked on
    the window shortened by one sample at each end, so whatever its centring)."""
    before, after = window // 2 - 1, (window - 1) // 2 - 1
    if after < 0:  # a window of two: the shortened window is empty
        return np.ones(x.shape, dtype=bool)
    along = np.ascontiguousarray(np.moveaxis(x, 1, -1))  # (C, K, S): samples last
    samples = along.shape[-1]
    # count[i]: steps j <= i (step j: between samples j-1 and j), padded with `before` copies
    # of the first count and `after` of the last, so that the shortened window of sample i,
    # [i - before, i + after] clipped to the motion, holds no step j with first < j <= last
    # when padded[i + before + after] == padded[i]
    padded = np.zeros(along.shape[:-1] + (before + samples + after,), dtype=np.int32)
    steps = np.abs(np.diff(along, axis=-1)) > tolerance
    np.cumsum(steps, axis=-1, dtype=np.int32, out=padded[..., before + 1 : before + samples])
    padded[..., before + samples :] = padded[..., before + samples - 1 : before + samples]
    return np.moveaxis(padded[..., before + after :] == padded[..., :samples], -1, 1)


@component("sensor_check", "plausibility")
class PlausibilityCheck:
    """Per channel: NaN/inf, out of range, stuck, velocity inconsistent with d(position)/dt."""

    def __init__(
        self,
        ranges: dict | None = None,
        stuck_window: int = 100,
        stuck_tolerance: float = 1e-9,
        stuck_motion: float = 1e-3,
        tolerance: dict | None = None,
        latch: bool = True,
    ) -> None:
        self.ranges = ranges
        self.stuck_window = stuck_window
        self.stuck_tolerance = stuck_tolerance
        self.stuck_motion = stuck_motion
        self.tolerance = tolerance
        self.latch = latch

    def fit(self, sample_time: float) -> PlausibilityCheck:
        """Validate the parameters for recordings sampled every `sample_time` s."""
        check_range(self, ("stuck_window",), "sensor_check", low=2)
        ranges = {**DEFAULT_RANGES, **(self.ranges or {})}
        for key, value in ranges.items():
            if len(value) != 2 or not value[0] < value[1]:
                raise ConfigError(
                    f"sensor_check.ranges.{key}: {value} must be [low, high] with low < high"
                )
        self.ranges_ = {k: (float(v[0]), float(v[1])) for k, v in ranges.items()}
        self.tolerance_ = {**DEFAULT_TOLERANCE, **(self.tolerance or {})}
        self.sample_time_ = float(sample_time)
        return self

    def check(
        self,
        data: np.ndarray,
        kinds: list[str],
        desired: np.ndarray,
        scale: np.ndarray,
        pairs: list[tuple[int, int]],
    ) -> tuple[np.ndarray, np.ndarray]:
        """Flag implausible samples.

        Args:
            data: (C, S, K) measured channels.
            kinds: channel kind of each column (``q_fb``, ``qd_fb``, ``ee_pos``, ``ee_vel``).
            desired: (S, K) planned value of each channel (stuck needs commanded motion).
            scale: (S, K) > 0, bound half-widths: which member of an inconsistent
                position/velocity pair is faulty is the one farther from its plan in these units.
            pairs: (position column, velocity column) pairs checked for consistency.

        Returns:
            flags (C, S, K) bool, latched from the first implausible sample when `latch`;
            reasons (C, K) int bit masks over REASONS.
        """
        from scipy.ndimage import maximum_filter1d, minimum_filter1d

        finite = np.isfinite(data)
        bits = (~finite).view(np.uint8)  # one byte of reason bits per sample (REASONS < 8)
        lo = np.array([self.ranges_.get(kind, (-np.inf, np.inf))[0] for kind in kinds])
        hi = np.array([self.ranges_.get(kind, (-np.inf, np.inf))[1] for kind in kinds])
        bits |= (finite & ((data < lo) | (data > hi))).view(np.uint8) << 1
        filled = data.copy(order="K")  # in the recording's layout
        np.copyto(filled, np.broadcast_to(desired[None], data.shape), where=~finite)
        w = self.stuck_window
        maybe = _maybe_flat(filled, w, self.stuck_tolerance)
        if maybe.any():  # a stuck signal is possible there, where the plan moves
            planned = maximum_filter1d(desired, w, axis=0) - minimum_filter1d(desired, w, axis=0)
            moving = planned >= self.stuck_motion
            if (maybe & moving[None]).any():
                spread = maximum_filter1d(filled, w, axis=1) - minimum_filter1d(filled, w, axis=1)
                bits |= ((spread <= self.stuck_tolerance) & moving[None]).view(np.uint8) << 2
        if pairs:  # all pairs at once, (C, S, pairs)
            p, v = (list(columns) for columns in zip(*pairs, strict=True))
            tol = np.array([float(self.tolerance_.get(kinds[i], np.inf)) for i in p])
            pos, vel = filled[:, :, p], filled[:, :, v]
            drift = pos - pos[:, :1] - cumulative_trapezoid(vel, self.sample_time_)
            bad = np.abs(drift) > tol
            if bad.any():  # blame the member of the pair farther from its plan
                off_p = np.abs(pos - desired[None, :, p]) / scale[None, :, p]
                off_v = np.abs(vel - desired[None, :, v]) / scale[None, :, v]
                n_bad = np.maximum(bad.sum(axis=1), 1)
                blame_p = (np.where(bad, off_p, 0).sum(axis=1) / n_bad) >= (
                    np.where(bad, off_v, 0).sum(axis=1) / n_bad
                )
                bits[:, :, p] |= (bad & blame_p[:, None]).view(np.uint8) << 3
                bits[:, :, v] |= (bad & ~blame_p[:, None]).view(np.uint8) << 3
        flags = bits != 0
        if self.latch:
            flags = np.maximum.accumulate(flags, axis=1)
        reasons = np.bitwise_or.reduce(bits, axis=1).astype(np.int64)
        return flags, reasons
