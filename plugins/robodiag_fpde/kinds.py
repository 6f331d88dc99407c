"""The kinds the fpde plugin declares: each one's interface as a typing.Protocol.

Components follow scikit-learn's contract: parameters in the constructor, ``fit`` learns state
into attributes ending in ``_`` and returns the component, no I/O.
"""

from __future__ import annotations

from typing import Any, Protocol

from robodiag.registry import kind


class BoundsModel(Protocol):
    """Bounds generator: bounds of the planned motion around each FPDE variable.

    After ``fit``: ``t_`` (S,), ``variables_`` (names, the end-effector axes first), ``axes_``,
    ``desired_``, ``lower_``, ``upper_`` (S, V) and ``link_lengths_`` (n,).
    """

    def fit(self, t: Any, q: Any, qd: Any, robot: Any, axes: tuple[str, ...] = ...) -> Any:
        """Learn the bounds of motion t (S,), q, qd (S, n) of `robot` along `axes`."""


class IntervalFilter(Protocol):
    """Interval filter: splits the motion into intervals, judges each against its bounds."""

    def fit(self, n_samples: int) -> Any:
        """Interval edges for `n_samples` samples (``edges_``)."""

    def apply(self, values: Any, lower: Any, upper: Any, ignore: Any = ...,
              skip: Any = ...) -> dict:
        """Per-interval faulty flags and characteristic values (CI, CV) of values (C, S, V)."""


class Reasoner(Protocol):
    """Component-based reasoning: the joints and links behind a faulty end-effector."""

    def fit(self, robot: Any, axes: tuple[str, ...]) -> Any:
        """Bind the kinematics of `robot` and the judged end-effector axes."""

    def reason(self, filtered: dict, index: Any, valid: Any, values: Any, desired: Any,
               half: Any) -> Any:
        """Fault names per cycle and interval, from the filtered variables."""


class SensorCheck(Protocol):
    """Sensor plausibility: flags samples of channels that cannot be right."""

    def fit(self, sample_time: float) -> Any:
        """Bind the sample time of the recording."""

    def check(self, data: Any, kinds: list, desired: Any, scale: Any, pairs: list) -> tuple:
        """(flags, reasons) of implausible samples of data (C, S, channels)."""


class ReactionPolicy(Protocol):
    """Fault reaction: what the robot does about each fault class."""

    def fit(self) -> Any:
        """Check the policy's settings."""

    def decide(self, faults: list) -> dict:
        """The reaction to the faults found (per fault class and overall)."""


kind("bounds", "bounds generator of the planned motion (FPDE)", BoundsModel)
kind("filter", "interval filter against the bounds (FPDE)", IntervalFilter)
kind("reasoner", "component-based fault reasoning (FPDE)", Reasoner)
kind("sensor_check", "sensor plausibility checks", SensorCheck)
kind("reaction", "fault reaction policy", ReactionPolicy)
