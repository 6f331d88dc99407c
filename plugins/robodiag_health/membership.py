"""Piecewise-linear membership functions (triangle, trapezoid) evaluated with numpy.

A set is given in config as ``{shape: triangle, points: [a, b, c]}`` or
``{shape: trapezoid, points: [a, b, c, d]}`` with ``a <= b <= c (<= d)``. Feet may lie outside the
universe (a shoulder set such as ``[-0.25, 0, 0.25]`` peaks on the universe edge). The values
match scikit-fuzzy's ``trimf`` / ``trapmf``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from robodiag.errors import ConfigError

#: shape name -> number of points it takes.
SHAPES: dict[str, int] = {"triangle": 3, "trapezoid": 4}


@dataclass(frozen=True)
class MembershipFunction:
    """One fuzzy set: its label and trapezoid corners ``a <= b <= c <= d``."""

    label: str
    shape: str
    points: tuple[float, ...]

    @property
    def corners(self) -> tuple[float, float, float, float]:
        """The set as a trapezoid (a triangle has ``b == c``)."""
        p = self.points
        return (p[0], p[1], p[1], p[2]) if self.shape == "triangle" else (p[0], p[1], p[2], p[3])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Membership of every value in `x` (any shape), in [0, 1]."""
        return trapezoid(np.asarray(x, dtype=float), *self.corners)


def trapezoid(x: np.ndarray, a: float, b: float, c: float, d: float) -> np.ndarray:
    """Trapezoid membership: 0 outside (a, d), 1 on [b, c], linear on the flanks."""
    rise = (x - a) / (b - a) if b > a else (x >= a).astype(float)
    fall = (d - x) / (d - c) if d > c else (x <= d).astype(float)
    return np.clip(np.minimum(rise, fall), 0.0, 1.0)


def parse_set(label: str, spec: Any, where: str) -> MembershipFunction:
    """A MembershipFunction from its config node; ConfigError naming `where` if malformed."""
    if not isinstance(spec, Mapping) or set(spec) != {"shape", "points"}:
        raise ConfigError(
            f"{where}.{label}: a set needs exactly 'shape' and 'points', got {spec!r}; "
            "e.g. {shape: triangle, points: [0.3, 0.6, 0.9]}"
        )
    shape = spec["shape"]
    if shape not in SHAPES:
        raise ConfigError(f"{where}.{label}: unknown shape '{shape}'; allowed: {', '.join(SHAPES)}")
    points = spec["points"]
    n = SHAPES[shape]
    ok_list = isinstance(points, (list, tuple)) and len(points) == n
    if not ok_list or not all(
        isinstance(p, (int, float)) and not isinstance(p, bool) and np.isfinite(p) for p in points
    ):
        raise ConfigError(f"{where}.{label}: a {shape} needs {n} finite numbers, got {points!r}")
    pts = tuple(float(p) for p in points)
    if any(q < p for p, q in zip(pts, pts[1:], strict=False)) or pts[0] == pts[-1]:
        raise ConfigError(
            f"{where}.{label}: points {list(pts)} must be non-decreasing with a non-zero width"
        )
    return MembershipFunction(label, shape, pts)


def uncovered(sets: list[MembershipFunction], grid: np.ndarray) -> tuple[float, float] | None:
    """First interval of `grid` where every set has zero membership, or None if covered."""
    total = np.max(np.stack([mf(grid) for mf in sets]), axis=0)
    holes = np.flatnonzero(total <= 0.0)
    if holes.size == 0:
        return None
    start = holes[0]
    breaks = np.flatnonzero(np.diff(holes) > 1)
    stop = holes[breaks[0]] if breaks.size else holes[-1]
    return float(grid[start]), float(grid[stop])
