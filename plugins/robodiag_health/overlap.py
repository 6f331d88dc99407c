"""Joint health indices from the overlap of two normal distributions (paper 001 Eqs. 14-17).

At every sample the original operations give a normal distribution N(mo, sigma) and the current
ones are assumed to share that sigma with mean mc. The overlap area of N(mo, sigma) and
N(mc, sigma) is 2 Phi(-|mo - mc| / (2 sigma)); a joint's index (JAEI or JTI) is its mean over the
samples of that joint's evaluation motion. RAEI and RTI are the minima over joints.

The sigma of a sample can be bounded from below in the signal's unit (``sigma_floor``) and
relative to the unit's own signal (``relative_floor``: a fraction of the RMS of the original
mean over the joint's own samples). The relative floor makes a deviation count by its size
against the robot's own commissioning signal, not against a cycle-to-cycle noise that can be
a fraction of an encoder count.
"""

from __future__ import annotations

import numpy as np

from robodiag.errors import DataError
from robodiag.registry import component


def overlap(mean_original: np.ndarray, sigma: np.ndarray, mean_current: np.ndarray) -> np.ndarray:
    """Overlap area 2 Phi(-|mo - mc| / (2 sigma)) elementwise; sigma 0 gives 1 if equal else 0."""
    from scipy.special import erfc

    gap = np.abs(np.asarray(mean_current, float) - np.asarray(mean_original, float))
    sigma = np.asarray(sigma, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(sigma > 0, gap / (2.0 * sigma), np.where(gap > 0, np.inf, 0.0))
    return erfc(z / np.sqrt(2.0))  # 2 Phi(-z) = erfc(z / sqrt 2)


@component("index", "overlap")
class OverlapIndex:
    """Per-joint index: mean over samples of the overlap of original and current distributions.

    Parameters:
        sigma_floor: lower bound on the original sigma at a sample (same unit as the signal);
            0 keeps the paper's formula, a small value keeps near-constant samples from
            dominating.
        relative_floor: lower bound on the original sigma as a fraction of each joint's RMS
            original mean over its own samples (the mask given to `fit`); 0 keeps the paper's
            formula.
    """

    def __init__(self, sigma_floor: float = 0.0, relative_floor: float = 0.0) -> None:
        self.sigma_floor = sigma_floor
        self.relative_floor = relative_floor

    def fit(self, mean: np.ndarray, sigma: np.ndarray, mask: np.ndarray | None = None
            ) -> OverlapIndex:
        """Learn the original per-sample mean and sigma, each (samples, joints); `mask` selects
        each joint's own samples for the relative floor (all samples when None)."""
        mean, sigma = np.asarray(mean, float), np.asarray(sigma, float)
        if mean.shape != sigma.shape or mean.ndim != 2:
            raise DataError(
                f"overlap index: original mean {mean.shape} and sigma {sigma.shape} must both be "
                "(samples, joints)"
            )
        if not (np.isfinite(mean).all() and np.isfinite(sigma).all()) or (sigma < 0).any():
            raise DataError("overlap index: original mean/sigma contain NaN, inf or sigma < 0")
        if not 0 <= self.sigma_floor < np.inf:
            raise DataError(
                f"overlap index: sigma_floor must be finite and >= 0, got {self.sigma_floor}"
            )
        if not 0 <= self.relative_floor < np.inf:
            raise DataError(
                f"overlap index: relative_floor must be finite and >= 0, got {self.relative_floor}"
            )
        own = _checked_mask(mask, mean.shape)
        scale = np.sqrt((mean**2 * own).sum(axis=0) / own.sum(axis=0))  # RMS per joint
        self.mean_ = mean
        self.sigma_ = np.maximum(sigma, np.maximum(self.sigma_floor, self.relative_floor * scale))
        return self

    def overlaps(self, current_mean: np.ndarray) -> np.ndarray:
        """Overlap at every sample and joint, shape (samples, joints)."""
        current_mean = np.asarray(current_mean, float)
        if current_mean.shape != self.mean_.shape:
            raise DataError(
                f"overlap index: current mean has shape {current_mean.shape}, the original "
                f"{self.mean_.shape} (samples, joints); evaluate with the same operation"
            )
        if not np.isfinite(current_mean).all():
            raise DataError("overlap index: the current operations contain NaN or inf values")
        return overlap(self.mean_, self.sigma_, current_mean)

    def index(self, current_mean: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Per-joint index (joints,): mean overlap over the samples selected by `mask`."""
        values = self.overlaps(current_mean)
        own = _checked_mask(mask, values.shape)
        return (values * own).sum(axis=0) / own.sum(axis=0)


def _checked_mask(mask: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
    """The (samples, joints) bool mask, all True when None; DataError if it does not fit."""
    if mask is None:
        return np.ones(shape, dtype=bool)
    mask = np.asarray(mask, bool)
    if mask.shape != shape or not mask.any(axis=0).all():
        raise DataError(
            f"overlap index: sample mask {mask.shape} must match {shape} and select at least "
            "one sample per joint"
        )
    return mask
