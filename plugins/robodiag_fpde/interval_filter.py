"""Interval filter of FPDE: per interval, the ratio of samples within bounds and the
characteristic value (the sample farthest outside its bound)."""

from __future__ import annotations

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.registry import component
from robodiag_fpde.checks import check_range


def interval_edges(n_samples: int, n_intervals: int) -> np.ndarray:
    """(N + 1,) sample edges: interval j holds samples ``[j*S//N, (j+1)*S//N)``."""
    return (np.arange(n_intervals + 1) * n_samples) // n_intervals


def interval_index(n_samples: int, n_intervals: int) -> tuple[np.ndarray, np.ndarray]:
    """Sample indices of each interval padded to equal length, and the padding mask.

    Returns (index (N, L), valid (N, L)) over the intervals of `interval_edges`, so
    equal-length intervals when N divides S.
    """
    edges = interval_edges(n_samples, n_intervals)
    sizes = np.diff(edges)
    width = int(sizes.max())
    offsets = np.arange(width)
    valid = offsets[None, :] < sizes[:, None]
    index = np.where(valid, edges[:-1, None] + offsets[None, :], edges[:-1, None])
    return index, valid


@component("filter", "interval")
class IntervalFilter:
    """N time intervals; faulty when the in-bounds ratio Pr_j < lambda; CI/CV per interval."""

    def __init__(self, n_intervals: int = 20, threshold: float = 1.0) -> None:
        self.n_intervals = n_intervals
        self.threshold = threshold

    def fit(self, n_samples: int) -> IntervalFilter:
        """Fix the interval layout for motions of `n_samples` samples."""
        check_range(self, ("n_intervals",), "filter", low=1)
        if not 0.0 < self.threshold <= 1.0:
            raise ConfigError(f"filter.threshold (lambda) must be in (0, 1], got {self.threshold}")
        if n_samples < self.n_intervals:
            raise DataError(
                f"motion has {n_samples} samples, fewer than filter.n_intervals="
                f"{self.n_intervals}; lower filter.n_intervals"
            )
        self.n_samples_ = int(n_samples)
        self.edges_ = interval_edges(n_samples, self.n_intervals)
        self.index_, self.valid_ = interval_index(n_samples, self.n_intervals)
        self.equal_ = bool(self.valid_.all())  # N divides S: interval j is a block of samples
        return self

    def any_within(self, mask: np.ndarray) -> np.ndarray:
        """(C, N, K): per interval, whether any of its samples of `mask` (C, S, K) is set."""
        if self.equal_:
            blocks = mask.reshape(mask.shape[0], self.n_intervals, -1, mask.shape[2])
        else:
            blocks = mask[:, self.index_] & self.valid_[None, :, :, None]
        return np.asarray(blocks.any(axis=2))

    def apply(
        self,
        values: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        ignore: np.ndarray | None = None,
        skip: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """Filter values (C, S, V) against bounds (S, V).

        `ignore` (C, S, V) bool marks samples not judged (counted as within bounds); `skip`
        (N,) bool marks intervals not judged (their ratio is kept, they are never faulty).
        Returns arrays (C, N, V): ``ratio`` Pr_j, ``faulty`` (Pr_j < lambda), ``ci`` sample
        index of the characteristic value (-1 where not faulty), ``cv`` its value (NaN where not
        faulty) and ``deviation`` its distance outside the bound (0 where not faulty).
        """
        if values.shape[1] != self.n_samples_:
            raise DataError(
                f"recording has {values.shape[1]} samples per cycle, the bounds {self.n_samples_}"
            )
        excess = np.maximum(values - upper[None], lower[None] - values)
        np.copyto(excess, np.inf, where=np.isnan(excess))  # NaN is never within bounds
        if ignore is not None:
            np.copyto(excess, -np.inf, where=ignore)
        c, n, width = values.shape[0], self.n_intervals, self.index_.shape[1]
        if self.equal_:  # the intervals tile the motion: a view, nothing gathered
            gathered = excess.reshape(c, n, width, -1)  # (C, N, L, V)
            masked = gathered
            outside = gathered > 0
        else:
            gathered = excess[:, self.index_, :]
            valid = self.valid_[None, :, :, None]
            masked = np.where(valid, gathered, -np.inf)
            outside = masked > 0
        counts = self.valid_.sum(axis=1)[None, :, None]
        ratio = 1.0 - np.count_nonzero(outside, axis=2) / counts
        faulty = ratio < self.threshold
        if skip is not None:
            faulty &= ~np.asarray(skip, dtype=bool)[None, :, None]
        pos = masked.argmax(axis=2)  # (C, N, V)
        ci = self.index_[np.arange(n)[None, :, None], pos]
        cv = np.take_along_axis(values, ci, axis=1)
        dev = np.take_along_axis(masked, pos[:, :, None, :], axis=2)[:, :, 0]
        return {
            "ratio": ratio,
            "faulty": faulty,
            "ci": np.where(faulty, ci, -1),
            "cv": np.where(faulty, cv, np.nan),
            "deviation": np.where(faulty, dev, 0.0),
        }
