"""The fleet plugin's computations on a synthetic store: sessions, history, ranking."""

from __future__ import annotations

import csv
import io

import pytest
from fleet_support import FakeStore, detect, diagnose, health
from robodiag_fleet import grading, history
from robodiag_fleet.records import sessions

from robodiag.tracking import RunRecord, accumulated_hours


def growing_fault() -> FakeStore:
    """Ten sessions of one unit whose RHI falls; detection alarms from the seventh on."""
    store = FakeStore()
    for k in range(10):
        rhi = 0.9 - 0.07 * k
        level = "good" if rhi > 5 / 6 else "slight_aging" if rhi > 0.5 else "medium_aging"
        stages = [detect(k >= 6, 5 if k >= 6 else None), health(rhi, level)]
        if k >= 6:
            stages.append(diagnose("belt_looseness_j5", 5))
        store.session("arm-1", *stages, seed="201")
    return store


def test_history_shows_rhi_falling_and_the_first_alarm():
    store = growing_fault()
    units = sessions(store.parents(), store.stages(), store.summary)
    arm = units["arm-1"]
    assert len(arm) == 10
    head = history.summary("arm-1", arm)
    assert head["first_alarm_run"] == 7
    assert head["first_alarm_joint"] == 5
    assert head["rhi_trend_per_run"] == pytest.approx(-0.07)
    assert head["first_rhi"] > head["latest_rhi"]
    table = history.rows(arm)
    assert [r["verdict"] for r in table] == ["OK"] * 6 + ["FAULT"] * 4
    assert table[6]["diagnosis"] == "belt_looseness_j5"
    parsed = list(csv.DictReader(io.StringIO(history.to_csv(table))))
    assert [float(r["rhi"]) for r in parsed] == pytest.approx([0.9 - 0.07 * k for k in range(10)],
                                                              abs=1e-4)
    assert parsed[0]["diagnosis"] == "" and parsed[-1]["joint"] == "5"
    text = history.text("arm-1", "delta_drv90l", table, head)
    assert "first alarm: run 7" in text and "trend -0.0700 per run" in text
    assert history.chart("arm-1", arm)[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_health_alarm_before_detection_is_the_first_alarm():
    store = FakeStore()
    store.session("a", health(0.8, "slight_aging"))
    store.session("a", health(0.4, "medium_aging", weakest=3))
    head = history.summary("a", sessions(store.parents(), store.stages(), store.summary)["a"])
    assert head["first_alarm_run"] == 2 and head["first_alarm_joint"] == 3


def test_failed_runs_and_unjudged_runs_are_no_session():
    store = FakeStore()
    store.session("a", detect(False))
    store.session("a", detect(True, 2), status="FAILED")
    store.session("a", ("history", {"sessions": 1}))  # a history run of the unit judges nothing
    units = sessions(store.parents(), store.stages(), store.summary)
    assert len(units["a"]) == 1 and units["a"][0].fault is False


def test_a_reused_stage_is_read_from_the_run_it_reused():
    store = FakeStore()
    first = store.session("a", detect(True, 4))
    store.session("a", detect(True, 4), reuse={"detect": f"{first}s0"})
    units = sessions(store.parents(), store.stages(), store.summary)
    assert [s.joint for s in units["a"]] == [4, 4]


def fleet_store() -> FakeStore:
    store = FakeStore()
    for unit in ("u01", "u02", "u03", "u05", "u06"):
        store.session(unit, detect(False), health(0.89, "good"))
    store.session("u04", detect(False), health(0.9, "good"))
    store.session("u04", detect(True, 2), diagnose("friction_j2", 2))
    store.session("u07", detect(True, 3), diagnose(None, 3))
    store.session("u08", detect(False), health(0.64, "slight_aging", weakest=5))
    store.session("u09", detect(True, 5), diagnose("belt_looseness_j5", 5))
    store.session("u09", detect(True, 5), diagnose("belt_looseness_j5", 5))
    store.session("u10", detect(True, 6))  # an old fault, since repaired
    store.session("u10", detect(False), health(0.88, "good"))
    return store


def test_fleet_ranks_faults_first_with_their_joints_then_warnings():
    store = fleet_store()
    states = grading.rank(sessions(store.parents(), store.stages(), store.summary), ["good"])
    assert [s.state for s in states[:4]] == ["FAULT", "FAULT", "FAULT", "WARN"]
    assert {s.unit: s.joint for s in states[:3]} == {"u04": 2, "u07": 3, "u09": 5}
    by_unit = {s.unit: s for s in states}
    assert by_unit["u04"].diagnosis == "friction_j2"
    assert by_unit["u07"].diagnosis == "not diagnosed"
    assert by_unit["u08"].state == "WARN" and by_unit["u08"].joint == 5
    assert by_unit["u10"].state == "OK" and by_unit["u10"].joint is None
    assert by_unit["u04"].rhi == pytest.approx(0.9)  # the latest RHI known
    assert by_unit["u09"].sessions == 2
    assert len(states) == 10


def test_hours_count_from_the_last_health_evaluation():
    def parent(t: int, hours: float, evaluated: bool) -> RunRecord:
        return RunRecord(f"r{t}", "FINISHED", t, {}, {
            "session_hours": hours, "health_evaluated": float(evaluated)})

    runs = [parent(1, 100, False), parent(2, 200, True), parent(3, 30, False),
            parent(4, 20, False)]
    assert accumulated_hours(runs[::-1]) == 50.0
    assert accumulated_hours(runs[:1]) == 100.0
    assert accumulated_hours([]) == 0.0
