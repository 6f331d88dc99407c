"""A unit's state from its sessions: FAULT, WARN or OK, and the fleet ranked worst first."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from robodiag_fleet.records import Session

#: States from worst to best.
STATES = ("FAULT", "WARN", "OK")


@dataclass
class UnitState:
    """The fleet line of one unit."""

    unit: str
    state: str
    rhi: float | None
    rhi_level: str | None
    joint: int | None
    diagnosis: str | None
    last_judged: str
    sessions: int
    alarm_by: list[str]
    seeds: list[str]


def unit_state(unit: str, history: Sequence[Session], ok_levels: Sequence[str]) -> UnitState:
    """FAULT when the unit's latest judged session found a fault (joint: the one named); else
    WARN when its latest RHI level is not one of `ok_levels` (joint: the weakest); else OK.
    RHI and level are the latest known."""
    latest = history[-1]
    with_rhi = [s for s in history if s.rhi is not None]
    rhi = with_rhi[-1].rhi if with_rhi else None
    level = with_rhi[-1].rhi_level if with_rhi else None
    joint = None
    if latest.fault:
        state, joint = "FAULT", latest.joint
    elif level is not None and level not in ok_levels:
        state, joint = "WARN", with_rhi[-1].weakest_joint
    else:
        state = "OK"
    seeds = sorted({s.seed for s in history if s.seed is not None})
    return UnitState(unit=unit, state=state, rhi=rhi, rhi_level=level,
                     joint=joint,
                     diagnosis=latest.diagnosis if latest.fault else None,
                     last_judged=latest.when, sessions=len(history),
                     alarm_by=list(latest.alarm_by), seeds=seeds)


def rank(units: dict[str, list[Session]], ok_levels: Sequence[str]) -> list[UnitState]:
    """Every unit's state, worst first: by state, then lowest RHI (unknown last), then name."""
    states = [unit_state(u, h, ok_levels) for u, h in units.items() if h]
    return sorted(states, key=lambda s: (STATES.index(s.state),
                                         s.rhi if s.rhi is not None else 2.0, s.unit))
