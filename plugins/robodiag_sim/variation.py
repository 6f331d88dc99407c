"""The twin's variation model by time scale: per robot (manufacturing), slow drift (warm-up),
per cycle (logger timing jitter, payload spread; sensor noise and quantisation come from the
sensor model, ``sensors``). The keys
and defaults are `RobotSpreadSettings`, `DriftSettings` and `CycleVariationSettings`
(``robodiag_sim.settings``); their
physical reasons are in the sim README ("Variation").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.settings import read_settings
from robodiag_sim.settings import (
    CycleVariationSettings,
    DriftSettings,
    RobotSpreadSettings,
    TorqueRippleSettings,
)

#: Seed stream of the per-robot draw (the cycle streams are 0-5 and 100+).
ROBOT_STREAM = 99


@dataclass
class Variation:
    """Manufacturing spread of one robot and the warm-up drift of its friction."""

    robot: RobotSpreadSettings
    drift: DriftSettings
    per_cycle: CycleVariationSettings
    ripple: TorqueRippleSettings

    @classmethod
    def from_config(cls, twin_cfg: Any) -> Variation:
        """Checked variation of ``robot.twin`` (``robot_spread``, ``drift``, ``per_cycle``)."""
        cfg = dict(twin_cfg or {})
        spread = _settings(RobotSpreadSettings, cfg.get("robot_spread"), "robot.twin.robot_spread")
        return cls(spread, _settings(DriftSettings, cfg.get("drift"), "robot.twin.drift"),
                   _settings(CycleVariationSettings, cfg.get("per_cycle"),
                             "robot.twin.per_cycle"),
                   _settings(TorqueRippleSettings, cfg.get("torque_ripple"),
                             "robot.twin.torque_ripple"))

    def friction_drift(self, minutes: np.ndarray) -> np.ndarray:
        """Friction factor at `minutes` of operation."""
        tau = self.drift.time_constant_min
        return 1.0 + self.drift.friction_cold * np.exp(-np.asarray(minutes, dtype=float) / tau)


def _settings(kind: type, node: Any, where: str) -> Any:
    out: Any = read_settings(node, kind, where)  # keys and types
    for f in fields(kind):
        value = getattr(out, f.name)
        if not (math.isfinite(value) and value >= 0):
            raise ConfigError(f"{where}.{f.name} must be a finite number >= 0, got {value!r}")
    check = getattr(out, "check", None)  # the kind's own further checks
    if check is not None:
        check(where)
    return out


@dataclass
class RobotUnit:
    """One robot's manufacturing draw: factors per joint and belt dead bands (rad)."""

    mass: np.ndarray
    friction: np.ndarray
    belt_tension: np.ndarray
    backlash: np.ndarray
    ripple_phase: np.ndarray


def draw_unit(spread: RobotSpreadSettings, n: int, seed: int) -> RobotUnit:
    """The robot of `seed`: the same draw for every recording made with that seed."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(ROBOT_STREAM,)))
    normal = rng.standard_normal((4, n))
    phase = rng.uniform(0.0, 2.0 * np.pi, n)
    return RobotUnit(
        mass=np.clip(1.0 + spread.mass * normal[0], 0.5, 1.5),
        friction=np.clip(1.0 + spread.friction * normal[1], 0.1, 3.0),
        belt_tension=np.clip(1.0 + spread.belt_tension * normal[2], 0.2, 2.0),
        backlash=np.abs(spread.backlash * normal[3]),
        ripple_phase=phase,
    )
