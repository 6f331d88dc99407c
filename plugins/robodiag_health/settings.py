"""The ``health`` config group: its settings dataclass (keys, types, defaults) and checks."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from robodiag.errors import ConfigError
from robodiag.settings import read_settings


@dataclass
class HealthSettings:
    """The ``health`` group (paper 001 §3.3, §4.4): JAEI/JTI overlap indices and the fuzzy RHI.

    The Mamdani system itself is the ``fuzzy`` group. When health runs (paper 001 Fig. 1) is
    the pipeline's follow-up rule on the root ``schedule`` group.
    """

    # fault_detected when RHI < alarm_level. 0.5 lies between the medium- and slight-aging
    # sets (centroids 1/3 and 2/3): the paper's normal robot (0.92) passes, belt looseness
    # (0.19) and increasing friction (0.08) alarm.
    alarm_level: float = 0.5
    # the paper's minimum numbers of evaluation operations: >= 30 original ones at start of
    # life (the baseline) and >= 10 current ones, averaged
    min_original: int = 30
    min_current: int = 10
    # JAEI/JTI index: mean over each joint's samples of 2 Phi(-|mo - mc| / (2 sigma)).
    # relative_floor bounds the original sigma from below by that fraction of the joint's RMS
    # signal over its own samples in the original operations (the robot's own commissioning):
    # a deviation counts by its size against the robot's signal, not against a cycle-to-cycle
    # spread of a fraction of an encoder count. 0 (and sigma_floor, in signal units, 0) is the
    # paper's formula: health.index.relative_floor=0.
    index: dict[str, Any] = field(
        default_factory=lambda: {"name": "overlap", "relative_floor": 0.05})
    plots: bool = True  # Fig. 14 surface and Fig. 7 membership-function plots as PNG artifacts
    surface_points: int = 51


def _number(values: Mapping[str, Any], key: str, low: float, high: float) -> float:
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"health.{key} must be a number, got {value!r}")
    if not low <= value <= high:
        raise ConfigError(
            f"health.{key} = {value} is outside [{low}, {high}]; fix it (health.{key}=...)"
        )
    return float(value)


def _integer(values: Mapping[str, Any], key: str, low: int) -> int:
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"health.{key} must be an integer >= {low}, got {value!r}")
    return value


def health_settings(cfg: Any) -> HealthSettings:
    """The ``health`` config node as HealthSettings, checked (defaults for absent keys)."""
    values = asdict(read_settings(cfg, HealthSettings, "health"))  # keys and types
    if "name" not in values["index"]:
        raise ConfigError(f"health.index must be {{name: overlap, ...}}, got {values['index']!r}")
    return HealthSettings(
        alarm_level=_number(values, "alarm_level", 0.0, 1.0),
        min_original=_integer(values, "min_original", 2),
        min_current=_integer(values, "min_current", 1),
        index=dict(values["index"]),
        plots=values["plots"],
        surface_points=_integer(values, "surface_points", 5),
    )
