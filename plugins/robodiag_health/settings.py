"""The ``health`` config group, checked: alarm level, when health is due, operation counts."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from robodiag.errors import ConfigError

DEFAULTS: dict[str, Any] = {
    "alarm_level": 0.5,
    "min_original": 30,
    "min_current": 10,
    "index": {"name": "overlap"},
    "plots": True,
    "surface_points": 51,
}


@dataclass(frozen=True)
class HealthSettings:
    """Validated ``health`` settings (see conf/health/default.yaml)."""

    alarm_level: float
    min_original: int
    min_current: int
    index: dict
    plots: bool
    surface_points: int


def _number(values: Mapping[str, Any], key: str, low: float, high: float) -> float:
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"health.{key} must be a number, got {value!r}")
    if not low <= value <= high:
        raise ConfigError(
            f"health.{key} = {value} is outside [{low}, {high}]; fix it in conf/health/"
        )
    return float(value)


def _integer(values: Mapping[str, Any], key: str, low: int) -> int:
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"health.{key} must be an integer >= {low}, got {value!r}")
    return value


def health_settings(cfg: Any) -> HealthSettings:
    """HealthSettings from the ``health`` config node (defaults for absent keys)."""
    from omegaconf import DictConfig, OmegaConf

    node = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else cfg
    node = dict(node or {})
    unknown = set(node) - set(DEFAULTS)
    if unknown:
        raise ConfigError(
            f"unknown key(s) {sorted(unknown)} in health; allowed: {', '.join(DEFAULTS)}"
        )
    values = {**DEFAULTS, **node}
    if not isinstance(values["index"], Mapping) or "name" not in values["index"]:
        raise ConfigError(f"health.index must be {{name: overlap, ...}}, got {values['index']!r}")
    if not isinstance(values["plots"], bool):
        raise ConfigError(f"health.plots must be true or false, got {values['plots']!r}")
    return HealthSettings(
        alarm_level=_number(values, "alarm_level", 0.0, 1.0),
        min_original=_integer(values, "min_original", 2),
        min_current=_integer(values, "min_current", 1),
        index=dict(values["index"]),
        plots=values["plots"],
        surface_points=_integer(values, "surface_points", 5),
    )
