"""`+robot=delta_drv90l +stage=health` end to end on the twin (paper 001 §4.4, Tables 7 and 8).

The twin's default severities are used as they are (never tuned here). What it shows (README,
"Health"): the healthy robot is "good"; increasing joint-5 friction is "severe aging" with joint
5 the minimum; a loose joint-5 belt is at least one level below normal, joint 5 named, and above
friction.
"""

from __future__ import annotations

import json

import pytest

import robodiag

# three twin runs (~25 s): python -m pytest -m slow tests/test_health_twin.py
pytestmark = pytest.mark.slow


def run(fault: str, tmp_path) -> dict:
    return robodiag.run(["+robot=delta_drv90l", "+stage=health", f"fault={fault}",
                         "tracking=none", "quiet=true", f"hydra.run.dir={tmp_path / fault}"])


@pytest.fixture(scope="module")
def summaries(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("twin")
    return {f: run(f, tmp) for f in ("none", "friction_j5", "belt_looseness_j5")}, tmp


def test_normal_robot_is_good(summaries):
    s = summaries[0]["none"]
    assert s["status"] == "finished" and s["stage"] == "health"
    assert s["rhi"] >= 0.85 and s["rhi_level"] == "good" and not s["fault_detected"]


def test_joint_5_friction_is_severe_aging_at_joint_5(summaries):
    s, normal = summaries[0]["friction_j5"], summaries[0]["none"]
    assert s["weakest_joint"] == 5 and s["fault_detected"]
    assert s["rhi"] < normal["rhi"] - 0.5 and s["rhi_level"] == "severe_aging"


def test_joint_5_belt_looseness_lowers_joint_5_angle_index(summaries):
    results, tmp = summaries
    table = {
        f: json.loads((tmp / f / "stages" / "health" / "files" / "health_indices.json").read_text())
        for f in ("none", "belt_looseness_j5")
    }
    loose, normal = table["belt_looseness_j5"], table["none"]
    assert loose["JAEI"][4] < normal["JAEI"][4] - 0.5  # joint 5 (index 4): 0.90 -> 0.10
    belt = results["belt_looseness_j5"]
    levels = ["severe_aging", "medium_aging", "slight_aging", "good"]
    assert belt["weakest_joint"] == 5 and belt["fault_detected"]
    assert levels.index(belt["rhi_level"]) <= levels.index(results["none"]["rhi_level"]) - 1
    assert belt["rhi"] > results["friction_j5"]["rhi"]
