"""The kinds the health plugin declares: each one's interface as a typing.Protocol."""

from __future__ import annotations

from typing import Any, Protocol

from robodiag.registry import kind


class HealthIndex(Protocol):
    """Health index of one signal: how far the current operations are from the original."""

    def fit(self, mean: Any, sigma: Any, mask: Any = ...) -> Any:
        """Per-sample mean and sigma of the original operations (samples, joints); `mask`:
        each joint's own samples."""

    def index(self, current_mean: Any, mask: Any = ...) -> Any:
        """Index per joint in [0, 1] (1: unchanged) of the current per-sample mean."""


class FuzzySystem(Protocol):
    """Fuzzy inference system: (RAEI, RTI) -> robot health index.

    After ``fit``: ``output_sets_`` (name -> (universe, membership)).
    """

    def fit(self, X: Any = ..., y: Any = ...) -> Any:
        """Build the membership functions and rules."""

    def evaluate(self, raei: Any, rti: Any) -> Any:
        """RHI for the inputs (scalars or arrays of one shape)."""


kind("index", "health index of one signal", HealthIndex)
kind("fuzzy", "fuzzy inference system", FuzzySystem)
