"""Entry-point module: the template plugin's kind, config groups, components and stage."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

from robodiag.registry import config_group, kind


class Smoother(Protocol):
    """Smooths a series along its last axis (a new kind, declared by this plugin)."""

    def smooth(self, x: Any) -> Any:
        """`x` (..., n) smoothed along its last axis, same shape."""


@dataclass
class DriftSettings:
    """``drift`` group: when a joint's tracking error has drifted from the reference."""

    joints: list[int] | None = None  # 1-based; null: every joint with q_cmd/q_fb channels
    threshold: float = 6.0  # alarm when the drift exceeds this many reference sigmas


kind("smoother", "smooths a series along its last axis", Smoother)
config_group("smoother", kind="smoother", default="moving_average")
config_group("drift", schema=DriftSettings)

from robodiag_template import components, stages  # noqa: E402, F401  (registrations)
