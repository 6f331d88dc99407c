"""Run rules on a control-chart series: Nelson rules 1-8 and the Western Electric rules.

Conventions (Minitab): strict comparisons of the deviation from the centre
line with k·sigma; a point on the centre line breaks a
same-side run; a tie breaks trend and alternation runs; the point that completes a pattern is
flagged, and every further point while the pattern continues; the "m of n beyond a zone" rules
flag only a point that is itself beyond the zone (windows are shorter at the start of a series).
With a time-varying centre line, trends and alternations are judged on the deviation from the
centre (with a constant centre, on the values themselves).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.registry import component
from robodiag_spc.runs import in_a_row, window_count

Flags = dict[int, np.ndarray]


def _prepare(values: Any, center: Any, sigma: Any) -> tuple[np.ndarray, np.ndarray]:
    """(deviation from the centre with the shape of `values`, sigma broadcastable to it)."""
    v = np.asarray(values, dtype=np.float64)
    c = np.asarray(center, dtype=np.float64)
    s = np.asarray(sigma, dtype=np.float64)
    if v.ndim == 0:
        raise DataError("rules: values must be a series (1-D or more), got a scalar")
    try:
        ok = np.broadcast_shapes(v.shape, c.shape, s.shape) == v.shape
    except ValueError:
        ok = False
    if not ok:
        raise DataError(
            f"rules: center {c.shape} and sigma {s.shape} do not broadcast to values {v.shape}; "
            "pass scalars or per-sample arrays"
        )
    dev = v - c
    if not (np.isfinite(dev).all() and np.isfinite(s).all()):
        raise DataError("rules: values, center or sigma contain NaN/inf; clean the series first")
    if (s < 0).any():
        raise DataError("rules: sigma must be >= 0 everywhere")
    return dev, s


def _positive_int(name: str, value: int, low: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < low:
        raise ConfigError(f"rules: '{name}' must be an integer >= {low}, got {value!r}")
    return value


def _parse_thresholds(
    thresholds: Mapping[Any, Any] | None, default: dict[int, int], rules: range
) -> dict[int, int]:
    if thresholds is None:
        return dict(default)
    parsed: dict[int, int] = {}
    for key, value in thresholds.items():
        text = str(key).lower().removeprefix("rule").strip()
        if not text.isdigit() or int(text) not in rules:
            raise ConfigError(
                f"rules.thresholds: unknown rule '{key}'; use rule numbers "
                f"{rules.start}..{rules.stop - 1} as keys"
            )
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
            raise ConfigError(
                f"rules.thresholds.{key}: {value!r} is not a count >= 0 (or null: not alarmed)"
            )
        parsed[int(text)] = int(value)
    return parsed


class _RuleSet:
    """Shared counting and alarm logic of a rule set (subclasses define ``flags``)."""

    rule_numbers: range = range(1, 1)
    default_thresholds: dict[int, int] = {}
    thresholds: dict[int, int]

    def flags(self, values: Any, center: Any, sigma: Any) -> Flags:  # pragma: no cover
        raise NotImplementedError

    def counts(self, flags: Flags) -> dict[int, np.ndarray]:
        """Number of flagged points per rule, summed over the last axis."""
        return {rule: f.sum(axis=-1) for rule, f in flags.items()}

    def alarm_thresholds(self) -> dict[int, int]:
        """Warning threshold per alarmed rule (rules absent here are counted, not alarmed)."""
        return dict(self.thresholds)

    def _check_params(self, lows: dict[str, int], windows: tuple[tuple[str, str], ...],
                      thresholds: Mapping[Any, Any] | None) -> None:
        """Validate integer parameters (name -> minimum), `k <= m` window pairs, thresholds."""
        for name, low in lows.items():
            _positive_int(name, getattr(self, name), low)
        for k, m in windows:
            if getattr(self, m) < getattr(self, k):
                raise ConfigError(
                    f"rules: need {k} <= {m}, got {k}={getattr(self, k)}, {m}={getattr(self, m)}"
                )
        self.thresholds = _parse_thresholds(thresholds, self.default_thresholds, self.rule_numbers)


def _beyond(dev: np.ndarray, limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(deviation above +limit, deviation below −limit), strict."""
    return dev > limit, dev < -limit


def _zones(values: Any, center: Any, sigma: Any) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray],
        tuple[np.ndarray, np.ndarray]]:
    """(deviation, sigma, |deviation|, beyond ±2 sigma pair, beyond ±1 sigma pair)."""
    dev, s = _prepare(values, center, sigma)
    return dev, s, np.abs(dev), _beyond(dev, 2.0 * s), _beyond(dev, s)


def _m_of_n(up: np.ndarray, down: np.ndarray, k: int, m: int) -> np.ndarray:
    """Points beyond a zone (same side) that complete `k` of the last `m` beyond it."""
    return (up & (window_count(up, m) >= k)) | (down & (window_count(down, m) >= k))


def _same_side(dev: np.ndarray, k: int) -> np.ndarray:
    return in_a_row(dev > 0, k) | in_a_row(dev < 0, k)


def _trend(dev: np.ndarray, k: int) -> np.ndarray:
    step = np.zeros(dev.shape, dtype=np.float64)
    step[..., 1:] = np.diff(dev, axis=-1)
    return in_a_row(step > 0, k - 1) | in_a_row(step < 0, k - 1)


def _alternating(dev: np.ndarray, k: int) -> np.ndarray:
    alt = np.zeros(dev.shape, dtype=bool)
    step = np.diff(dev, axis=-1)
    alt[..., 2:] = (step[..., 1:] * step[..., :-1]) < 0
    return in_a_row(alt, k - 2)


@component("rules", "nelson")
class NelsonRules(_RuleSet):
    """Nelson rules 1-8 with Minitab conventions; per-rule flags, counts and warning thresholds.

    Args:
        k2: points in a row on the same side of the centre (rule 2).
        k3: points in a row all increasing or all decreasing (rule 3).
        k4: points in a row alternating up and down (rule 4).
        k5, m5: `k5` of `m5` points beyond 2 sigma on the same side (rule 5).
        k6, m6: `k6` of `m6` points beyond 1 sigma on the same side (rule 6).
        k7: points in a row within 1 sigma, either side (rule 7).
        k8: points in a row beyond 1 sigma, either side (rule 8).
        thresholds: warning threshold per rule number (alarm when a rule's count exceeds it);
            rules not listed are counted, not alarmed. Default: rules 1, 5, 6, 8 at 50, 100,
            300, 200 (paper 001).
    """

    rule_numbers = range(1, 9)
    default_thresholds = {1: 50, 5: 100, 6: 300, 8: 200}

    def __init__(
        self,
        k2: int = 9,
        k3: int = 6,
        k4: int = 14,
        k5: int = 2,
        m5: int = 3,
        k6: int = 4,
        m6: int = 5,
        k7: int = 15,
        k8: int = 8,
        thresholds: dict | None = None,
    ) -> None:
        self.k2, self.k3, self.k4, self.k5, self.m5 = k2, k3, k4, k5, m5
        self.k6, self.m6, self.k7, self.k8 = k6, m6, k7, k8
        self._check_params(
            {"k2": 1, "k3": 2, "k4": 3, "k5": 1, "m5": 1, "k6": 1, "m6": 1, "k7": 1, "k8": 1},
            (("k5", "m5"), ("k6", "m6")), thresholds,
        )

    def flags(self, values: Any, center: Any, sigma: Any) -> Flags:
        """Per-rule boolean flags, same shape as `values` (rules run along the last axis).

        `center` and `sigma` are scalars or arrays broadcastable to `values` (per-sample limits).
        """
        dev, s, adev, (up2, dn2), (up1, dn1) = _zones(values, center, sigma)
        return {
            1: adev > 3.0 * s,
            2: _same_side(dev, self.k2),
            3: _trend(dev, self.k3),
            4: _alternating(dev, self.k4),
            5: _m_of_n(up2, dn2, self.k5, self.m5),
            6: _m_of_n(up1, dn1, self.k6, self.m6),
            7: in_a_row(adev < s, self.k7),
            8: in_a_row(adev > s, self.k8),
        }


@component("rules", "western_electric")
class WesternElectricRules(_RuleSet):
    """Western Electric rules 1-4: 3 sigma, 2 of 3 beyond 2, 4 of 5 beyond 1, 8 on one side.

    Args:
        k2, m2: `k2` of `m2` points beyond 2 sigma on the same side (rule 2).
        k3, m3: `k3` of `m3` points beyond 1 sigma on the same side (rule 3).
        k4: points in a row on the same side of the centre (rule 4).
        thresholds: warning threshold per rule number; default rules 1, 2, 3 at 50, 100, 300
            (the paper's thresholds of the matching Nelson rules 1, 5, 6).
    """

    rule_numbers = range(1, 5)
    default_thresholds = {1: 50, 2: 100, 3: 300}

    def __init__(
        self,
        k2: int = 2,
        m2: int = 3,
        k3: int = 4,
        m3: int = 5,
        k4: int = 8,
        thresholds: dict | None = None,
    ) -> None:
        self.k2, self.m2, self.k3, self.m3, self.k4 = k2, m2, k3, m3, k4
        self._check_params(dict.fromkeys(("k2", "m2", "k3", "m3", "k4"), 1),
                           (("k2", "m2"), ("k3", "m3")), thresholds)

    def flags(self, values: Any, center: Any, sigma: Any) -> Flags:
        """Per-rule boolean flags, same shape as `values` (rules run along the last axis)."""
        dev, s, adev, (up2, dn2), (up1, dn1) = _zones(values, center, sigma)
        return {
            1: adev > 3.0 * s,
            2: _m_of_n(up2, dn2, self.k2, self.m2),
            3: _m_of_n(up1, dn1, self.k3, self.m3),
            4: _same_side(dev, self.k4),
        }
