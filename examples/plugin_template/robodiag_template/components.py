"""The plugin's components: a smoother (a kind this plugin declares) and a rules set (a kind
another plugin declares). Parameters in the constructor, no I/O, numpy only."""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.registry import component


@component("smoother", "moving_average")
class MovingAverage:
    """Centred moving average over the last axis (edges: the shorter window that fits)."""

    def __init__(self, window: int = 5) -> None:
        self.window = window

    def smooth(self, x: Any) -> np.ndarray:
        """`x` (..., n) averaged over `window` neighbours along its last axis."""
        if isinstance(self.window, bool) or not isinstance(self.window, int) or self.window < 1:
            raise ConfigError(f"smoother.window must be an integer >= 1, got {self.window!r}")
        x = np.asarray(x, dtype=float)
        w = min(self.window, x.shape[-1])
        padded = np.concatenate([np.zeros(x.shape[:-1] + (1,)), np.cumsum(x, axis=-1)], axis=-1)
        idx = np.arange(x.shape[-1])
        lo = np.clip(idx - w // 2, 0, x.shape[-1] - w)
        return (padded[..., lo + w] - padded[..., lo]) / w


@component("rules", "streak")
class StreakRules:
    """One rule: `k` points in a row on one side of the centre line (vectorised)."""

    rule_numbers = range(1, 2)

    def __init__(self, k: int = 9, threshold: int | None = 50) -> None:
        self.k = k
        self.threshold = threshold

    def flags(self, values: Any, center: Any, sigma: Any) -> dict[int, np.ndarray]:
        """{1: mask} flagging every point that ends a run of >= k on one side."""
        side = np.sign(np.asarray(values, dtype=float) - np.asarray(center, dtype=float))
        idx = np.arange(side.shape[-1])
        start = np.ones(side.shape, dtype=bool)  # a run starts where the side changes
        start[..., 1:] = side[..., 1:] != side[..., :-1]
        first = np.maximum.accumulate(np.where(start, idx, 0), axis=-1)
        run = np.where(side == 0, 0, idx - first + 1)  # a point on the centre line breaks it
        return {1: run >= self.k}

    def counts(self, flags: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
        """Flagged points per rule over the last axis."""
        return {rule: f.sum(axis=-1) for rule, f in flags.items()}

    def alarm_thresholds(self) -> dict[int, int]:
        """Rule 1 alarms at `threshold` flagged points (None: counted only)."""
        return {} if self.threshold is None else {1: int(self.threshold)}
