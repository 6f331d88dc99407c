"""The ``fleet_view`` config group: how the history and fleet stages read and grade units."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from robodiag.errors import ConfigError
from robodiag.settings import read_settings


@dataclass
class FleetViewSettings:
    """Settings of ``+stage=history`` and ``+stage=fleet`` (the ``fleet_view`` group).

    Attributes:
        ok_levels: RHI levels at which a unit without a detected fault is OK; at any other
            level it is WARN.
        max_runs: newest stage runs of the robot type read from the store per look-up.
        recent: sessions of each unit drawn in the fleet page's RHI chart.
    """

    ok_levels: list[str] = field(default_factory=lambda: ["good"])  # other levels: WARN
    max_runs: int = 20000  # newest stage runs read from the store
    recent: int = 20  # sessions per unit in the fleet page's chart


def fleet_view_settings(node: Any) -> FleetViewSettings:
    """The ``fleet_view`` node checked."""
    settings = read_settings(node, FleetViewSettings, "fleet_view")
    levels = settings.ok_levels
    if not isinstance(levels, list) or not levels or not all(isinstance(v, str) for v in levels):
        raise ConfigError(f"fleet_view.ok_levels must be a non-empty list of RHI level names, "
                          f"got {levels!r}")
    for key in ("max_runs", "recent"):
        value = getattr(settings, key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ConfigError(f"fleet_view.{key} must be an integer >= 1, got {value!r}")
    return settings
