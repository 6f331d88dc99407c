"""Stages ``fleet.history`` (one unit over time) and ``fleet.view`` (every unit, worst first).

Both read the tracking store only: the runs of the robot type tagged ``robot.unit`` and the
summaries their judging stages wrote. Neither computes a verdict of its own.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from typing import Any

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.registry import stage
from robodiag_fleet import grading, history, page
from robodiag_fleet.records import read_store
from robodiag_fleet.settings import fleet_view_settings


def _check(cfg: Any) -> None:
    fleet_view_settings(cfg.get("fleet_view"))


def _store(ctx: StageContext, what: str) -> None:
    if ctx.tracking_uri is None:
        raise ConfigError(f"+stage={what} reads the units' runs from the tracking store; "
                          "tracking=none has none (use tracking=sqlite or tracking=server)")


def _known(units: dict[str, Any]) -> str:
    names = sorted(units)
    return ", ".join(names[:20]) + (f" and {len(names) - 20} more" if len(names) > 20 else "")


@stage("fleet.history", config=("robot", "fleet_view"), cache=False, check=_check)
def unit_history(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """A unit's verdicts, RHI and diagnoses over its sessions (CSV, PNG)."""
    settings = fleet_view_settings(cfg.get("fleet_view"))
    robot, unit = str(cfg.robot.name), cfg.robot.get("unit")
    _store(ctx, "history")
    if unit is None:
        known = read_store(ctx, robot, settings.max_runs)
        raise ConfigError(f"+stage=history needs robot.unit=<id>; units of {robot} in "
                          f"{ctx.tracking_uri}: {_known(known) or 'none yet'}")
    units = read_store(ctx, robot, settings.max_runs, str(unit))
    sessions = units.get(str(unit))
    if not sessions:
        known = read_store(ctx, robot, settings.max_runs)
        raise ConfigError(f"unknown unit '{unit}': no judged run of {robot} has robot.unit="
                          f"{unit} in {ctx.tracking_uri}; known units: "
                          f"{_known(known) or 'none yet'}")
    table = history.rows(sessions)
    head = history.summary(str(unit), sessions)
    seeds = sorted({s.seed for s in sessions if s.seed is not None})
    if len(seeds) > 1:
        ctx.log(f"unit {unit} was simulated with acquire.seed {', '.join(seeds)}: one unit "
                "should be one twin draw (see docs/fleet.md)")
    return {"summary": head,
            "files": {"history.csv": history.to_csv(table),
                      "history.png": history.chart(str(unit), sessions)},
            "text": history.text(str(unit), robot, table, head)}


def fleet_text(robot: str, states: list[grading.UnitState]) -> str:
    """One line per unit, worst first."""
    counts = {k: sum(s.state == k for s in states) for k in grading.STATES}
    lines = [f"fleet of {robot}: {len(states)} units ("
             + ", ".join(f"{n} {k}" for k, n in counts.items()) + "), worst first"]
    fmt = "{:16} {:5} {:>6} {:14} {:>5} {:24} {:19} {:>8}"
    lines.append(fmt.format("unit", "state", "RHI", "level", "joint", "diagnosis",
                            "last judged (UTC)", "sessions"))
    for s in states:
        lines.append(fmt.format(s.unit[:16], s.state, "-" if s.rhi is None else f"{s.rhi:.3f}",
                                s.rhi_level or "-", "-" if s.joint is None else s.joint,
                                (s.diagnosis or "-")[:24], s.last_judged, s.sessions))
    return "\n".join(lines)


@stage("fleet.view", config=("robot", "fleet_view"), cache=False, check=_check)
def fleet_view(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Every unit of the robot type: OK / WARN / FAULT, worst first; a static HTML page."""
    settings = fleet_view_settings(cfg.get("fleet_view"))
    robot = str(cfg.robot.name)
    _store(ctx, "fleet")
    units = read_store(ctx, robot, settings.max_runs)
    if not units:
        raise ConfigError(f"+stage=fleet: no judged run of {robot} with a robot.unit in "
                          f"{ctx.tracking_uri}; judge units first, e.g. +robot={robot} "
                          "+stage=detect robot.unit=<id>")
    states = grading.rank(units, settings.ok_levels)
    generated = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())
    html = page.render(robot, states, units, settings.recent, generated)
    worst = states[0]
    lines = [",".join(("unit", "state", "rhi", "rhi_level", "joint", "diagnosis",
                       "last_judged_utc", "sessions"))]
    lines += [",".join(str(v) if v is not None else "" for v in (
        s.unit, s.state, None if s.rhi is None else f"{s.rhi:.4f}", s.rhi_level, s.joint,
        s.diagnosis, s.last_judged, s.sessions)) for s in states]
    summary = {"units": len(states),
               **{k.lower(): sum(s.state == k for s in states) for k in grading.STATES},
               "worst_unit": worst.unit, "worst_state": worst.state,
               "ranking": [asdict(s) for s in states]}
    return {"summary": summary,
            "files": {"fleet.html": html, "fleet.csv": "\n".join(lines) + "\n"},
            "text": fleet_text(robot, states) + "\nfleet page: "
                    f"{ctx.run_dir / 'stages' / ctx.stage / 'files' / 'fleet.html'}"}
