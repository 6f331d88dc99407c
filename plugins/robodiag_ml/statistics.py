"""Per-channel statistics of whole operations (``features`` kind ``channel_statistics``).

Each channel of ``channels`` (selectors as in :mod:`robodiag_ml.features`: a name, a derived
``<x>_err_<i>``, ``kind:<kind>`` or ``all``) gives one feature per statistic of ``stats``,
named ``<channel>.<stat>``:

- ``mean``, ``std``, ``min``, ``max``, ``rms``, ``ptp`` (as ``signal_features``);
- ``skew`` and ``kurtosis`` (excess, 0 for a normal distribution), the biased moment
  estimates; 0 for a constant channel;
- ``slope``: the least-squares slope over the operation, per second;
- ``first``, ``last``: the first and last sample.

Nothing is learned from the labels: ``fit`` only resolves the channels.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag.registry import component
from robodiag_ml.features import resolve_channels, signals


def _moments(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    centred = x - x.mean(axis=1, keepdims=True)
    return tuple((centred**k).mean(axis=1) for k in (2, 3, 4))


def _skew(x: np.ndarray) -> np.ndarray:
    m2, m3, _ = _moments(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(m2 > 0, m3 / np.where(m2 > 0, m2, 1.0) ** 1.5, 0.0)


def _kurtosis(x: np.ndarray) -> np.ndarray:
    m2, _, m4 = _moments(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(m2 > 0, m4 / np.where(m2 > 0, m2, 1.0) ** 2 - 3.0, 0.0)


def _slope(x: np.ndarray, dt: float) -> np.ndarray:
    t = np.arange(x.shape[1]) * dt
    centred = t - t.mean()
    return np.tensordot(centred, x, axes=(0, 1)) / (centred @ centred)


#: statistic -> function of (operations, samples, channels) and the sample time.
STATISTICS: dict[str, Callable[[np.ndarray, float], np.ndarray]] = {
    "mean": lambda x, dt: x.mean(axis=1),
    "std": lambda x, dt: x.std(axis=1),
    "min": lambda x, dt: x.min(axis=1),
    "max": lambda x, dt: x.max(axis=1),
    "rms": lambda x, dt: np.sqrt((x**2).mean(axis=1)),
    "ptp": lambda x, dt: np.ptp(x, axis=1),
    "skew": lambda x, dt: _skew(x),
    "kurtosis": lambda x, dt: _kurtosis(x),
    "slope": _slope,
    "first": lambda x, dt: x[:, 0],
    "last": lambda x, dt: x[:, -1],
}


@component("features", "channel_statistics")
class ChannelStatistics:
    """Statistics of every selected channel over each whole operation."""

    def __init__(self, channels: list | None = None, stats: list | None = None) -> None:
        self.channels = ["all"] if channels is None else channels
        self.stats = list(STATISTICS) if stats is None else stats

    def validate_config(self) -> None:
        """ConfigError for unknown statistics or malformed lists, before anything runs."""
        for key in ("channels", "stats"):
            value = getattr(self, key)
            if not isinstance(value, list) or not value or not all(
                isinstance(v, str) for v in value
            ):
                raise ConfigError(f"features.{key} must be a non-empty list of names, got "
                                  f"{value!r}")
        unknown = [s for s in self.stats if s not in STATISTICS]
        if unknown:
            raise ConfigError(f"features.stats: unknown statistic '{unknown[0]}'; choose from "
                              f"{', '.join(STATISTICS)}")

    def fit(self, rec: Recording, y: np.ndarray | None = None) -> ChannelStatistics:
        """Resolve the channels of `rec` (the labels are not used)."""
        self.validate_config()
        self.channels_ = resolve_channels(rec, list(self.channels), "features.channels")
        self.feature_names_ = self._names()
        return self

    def _names(self) -> list[str]:
        return [f"{ch}.{s}" for ch in self.channels_ for s in self.stats]

    def fitted_state(self) -> dict[str, Any]:
        """The resolved channels (JSON-able)."""
        return {"channels": list(self.channels_)}

    def with_state(self, state: dict[str, Any]) -> ChannelStatistics:
        """This extractor with the channels of ``fitted_state`` restored."""
        self.validate_config()
        self.channels_ = [str(c) for c in state["channels"]]
        self.feature_names_ = self._names()
        return self

    def transform(self, rec: Recording) -> np.ndarray:
        """Features of every operation, shape (operations, channels x stats), channel-major."""
        if not hasattr(self, "channels_"):
            raise RuntimeError("ChannelStatistics.transform before fit")
        x = signals(rec, self.channels_)
        values = np.stack([STATISTICS[s](x, rec.sample_time) for s in self.stats], axis=-1)
        return values.reshape(rec.n_cycles, -1)


#: Trees of the statistics-forest baseline (``evaluate.baseline: stats_forest``).
BASELINE_TREES = 500


def forest_baseline(rec: Recording) -> tuple[np.ndarray, Callable[[], Any], str]:
    """The ``stats_forest`` baseline of ``ml.evaluate``: every statistic of every channel of
    `rec` (label-free, so computed once for all folds), a factory of the unfitted 500-tree
    random forest (seed 0), and its description."""
    extractor = ChannelStatistics().fit(rec)

    def model() -> Any:
        from sklearn.ensemble import RandomForestClassifier

        return RandomForestClassifier(n_estimators=BASELINE_TREES, random_state=0, n_jobs=1)

    what = (f"random forest, {BASELINE_TREES} trees, on {len(extractor.feature_names_)} "
            f"statistics ({', '.join(extractor.stats)}) of {', '.join(extractor.channels_)}")
    return extractor.transform(rec), model, what
