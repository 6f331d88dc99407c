"""FPDE on the Beagle 2 digital twin through the public entry point (robodiag.run)."""

from __future__ import annotations

import json

import pytest

import robodiag


def fpde_run(tmp_path, *overrides):
    return robodiag.run(["+robot=beagle2", "tracking=none", f"hydra.run.dir={tmp_path / 'run'}",
                         "quiet=true", *overrides])


def intervals(summary):
    return summary["faulty_intervals"]


def test_default_case_study_is_detected_in_its_intervals_and_isolated(tmp_path):
    summary = fpde_run(tmp_path, "+stage=report")
    assert summary["status"] == "finished" and summary["fault_detected"] is True
    # case study (conf/fault/beagle2_case_study.yaml): collision on joint 2 in interval 2,
    # link 2 deflection in 7, joint-1 servo fault in 12, joint-3 friction in 16-17; 13 and 18
    # are the servo settling after the faults end
    assert intervals(summary) == [2, 7, 12, 13, 16, 17, 18]
    report = json.loads((tmp_path / "run" / "stages" / "report" / "files" / "fpde_report.json")
                        .read_text())
    faults = {i["interval"]: i["faults"] for i in report["cycles"][0]["faulty_intervals"]}
    # the case-study line of docs/results.md: settling carries J1 into 13 and J3 (with Myv) into 18
    assert faults == {2: ["J2"], 7: ["L2"], 12: ["J1"], 13: ["J1"], 16: ["J3"], 17: ["J3"],
                      18: ["J3", "Myv"]}
    text = (tmp_path / "run" / "stages" / "report" / "files" / "output.txt").read_text()
    assert "CIx" in text and "reaction: emergency_stop" in text


@pytest.mark.parametrize("bounds", ["kinematic", "dynamic"])
def test_healthy_twin_has_no_faulty_interval(tmp_path, bounds):
    summary = fpde_run(tmp_path, "+stage=detect", "fault=none", f"bounds={bounds}")
    assert summary["fault_detected"] is False and intervals(summary) == []
