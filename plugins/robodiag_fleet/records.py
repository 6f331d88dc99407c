"""A unit's judged sessions, read from the tracking store's runs and their stage summaries.

A session is one finished pipeline run of a unit (tag ``robot.unit``) in which a stage judged
the robot (its summary has ``fault_detected``) or diagnosed it (``diagnosis``). The figures
are the stages' own summary keys: ``fault_detected``, ``most_responsible_joint``, ``rhi``,
``rhi_level``, ``weakest_joint``, ``diagnosis``, ``diagnosis_joint``; the parent's
``work_hours`` and the twin's ``seed`` tag come along when present.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any

#: Tag naming a run's unit (set by the runner on every run of a unit).
UNIT_TAG = "robot.unit"
PARENT_TAG = "mlflow.parentRunId"
KIND_TAG = "robodiag.kind"


@dataclass
class Session:
    """What one run found out about one unit."""

    unit: str
    run_id: str
    start_ms: int
    fault: bool = False
    alarm_by: list[str] = field(default_factory=list)  # stages that found a fault
    judged_by: list[str] = field(default_factory=list)  # stages that judged
    joint: int | None = None
    rhi: float | None = None
    rhi_level: str | None = None
    weakest_joint: int | None = None  # the joint of lowest health (with an RHI)
    diagnosis: str | None = None
    work_hours: float | None = None
    seed: str | None = None

    @property
    def when(self) -> str:
        """The session's start, UTC, to the second."""
        moment = datetime.fromtimestamp(self.start_ms / 1000, tz=timezone.utc)
        return moment.strftime("%Y-%m-%d %H:%M:%S")


def _int(value: Any) -> int | None:
    return int(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _number(value: Any) -> float | None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    return float(value) if ok else None


def _fold(session: Session, stage: str, summary: dict[str, Any]) -> None:
    """Merge one stage's summary into its session."""
    verdict = summary.get("fault_detected")
    if isinstance(verdict, bool):
        session.judged_by.append(stage)
        if verdict:
            session.fault = True
            session.alarm_by.append(stage)
            joint = _int(summary.get("most_responsible_joint"))
            if joint is None:
                joint = _int(summary.get("weakest_joint"))
            if joint is not None and session.joint is None:
                session.joint = joint
    if _number(summary.get("rhi")) is not None:
        session.rhi = _number(summary.get("rhi"))
        level = summary.get("rhi_level")
        session.rhi_level = str(level) if level is not None else None
        session.weakest_joint = _int(summary.get("weakest_joint"))
    if "diagnosis" in summary:
        diagnosis = summary.get("diagnosis")
        session.diagnosis = str(diagnosis) if diagnosis else "not diagnosed"
        joint = _int(summary.get("diagnosis_joint"))
        if session.joint is None and joint is not None:
            session.joint = joint


def sessions(parents: Iterable[Any], stages: Iterable[Any],
             summary: Callable[[str], dict[str, Any] | None]) -> dict[str, list[Session]]:
    """Per unit, its judged sessions, oldest first.

    `parents` and `stages` are `robodiag.tracking.RunRecord`s of pipeline and stage runs;
    only finished parents count. `summary(run_id)` gives a stage run's summary; a stage run
    that reused another's result is read from that one (tag ``reused_from``).
    """
    found: dict[str, Session] = {}
    for run in parents:
        unit = run.tags.get(UNIT_TAG)
        if not unit or run.status != "FINISHED":
            continue
        found[run.run_id] = Session(unit=str(unit), run_id=run.run_id, start_ms=run.start_ms,
                                    work_hours=_number(run.metrics.get("work_hours")),
                                    seed=run.tags.get("seed"))
    for run in sorted(stages, key=lambda r: r.start_ms):
        session = found.get(run.tags.get(PARENT_TAG, ""))
        if session is None or run.status != "FINISHED":
            continue
        stage = str(run.tags.get("stage", "?"))
        data = summary(run.tags.get("reused_from") or run.run_id)
        if data:
            _fold(session, stage, data)
    units: dict[str, list[Session]] = {}
    for session in sorted(found.values(), key=lambda s: s.start_ms):
        if session.judged_by or session.diagnosis is not None:
            units.setdefault(session.unit, []).append(session)
    return units


def read_store(ctx: Any, robot: str, max_runs: int, unit: str | None = None
               ) -> dict[str, list[Session]]:
    """The judged sessions of `robot`'s units (of `unit` only, if given) in the run's store."""
    where = f"tags.robot = '{robot}' and tags.`{UNIT_TAG}` != ''"
    if unit is not None:
        where = f"tags.robot = '{robot}' and tags.`{UNIT_TAG}` = '{unit}'"
    runs = ctx.search_runs(where, max_runs)
    parents = [r for r in runs if r.tags.get(KIND_TAG) == "pipeline"]
    stages = [r for r in runs if r.tags.get(KIND_TAG) == "stage"]
    cache: dict[str, dict[str, Any] | None] = {}

    def summary(run_id: str) -> dict[str, Any] | None:
        if run_id not in cache:
            cache[run_id] = ctx.run_summary(run_id)
        return cache[run_id]

    return sessions(parents, stages, summary)
