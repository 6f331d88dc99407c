"""The kinds the spc plugin declares: each one's interface as a typing.Protocol."""

from __future__ import annotations

from typing import Any, Protocol

from robodiag.registry import kind


class Preprocess(Protocol):
    """Channel preprocessing: recordings -> normalised channels (weights from normal data).

    After ``fit``: ``channels_`` (names of the output channels).
    """

    def fit(self, reference: Any) -> Any:
        """Learn shift/scale weights (and reference signals) from normal cycles."""

    def transform(self, rec: Any, cycles: slice = ..., out: Any = ...) -> Any:
        """Normalised channels (cycles, samples, channels_) of a Recording."""


class Projection(Protocol):
    """Projection of channels to a few components (``components_`` after ``fit``)."""

    def fit(self, x: Any) -> Any:
        """Learn the projection from normal data x (rows, channels)."""

    def transform(self, x: Any) -> Any:
        """Projected values (..., components) of x (..., channels)."""


class Chart(Protocol):
    """Control chart with time-varying limits from normal cycles.

    After ``fit``: ``center_``, ``ucl_``, ``lcl_``, ``sigma_`` (per time), ``rbar_``,
    ``r_ucl_``, ``r_lcl_``; ``n`` (group size).
    """

    def fit(self, y: Any) -> Any:
        """Limits from projected normal cycles y (cycles, samples)."""

    def groups(self, y: Any) -> tuple:
        """(xbar, r) running sample-group means and ranges of y (cycles, samples)."""

    def beyond(self, xbar: Any, r: Any) -> tuple:
        """Masks of Xbar and R values beyond their limits."""


class RuleSet(Protocol):
    """Run rules on a chart series. ``rule_numbers``: the rules it has (a range)."""

    rule_numbers: range

    def flags(self, values: Any, center: Any, sigma: Any) -> dict:
        """rule number -> boolean mask of flagged points of values (..., points)."""

    def counts(self, flags: dict) -> dict:
        """rule number -> flagged points counted over the last axis."""

    def alarm_thresholds(self) -> dict:
        """rule number -> count that raises an alarm (rules absent are counted only)."""


kind("preprocess", "channel preprocessing and normalisation", Preprocess)
kind("projection", "projection of channels to a few components", Projection)
kind("chart", "control chart with time-varying limits", Chart)
kind("rules", "run rules on a chart series", RuleSet)
