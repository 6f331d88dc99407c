"""Scoring FPDE reports against per-sample truth: precision, recall, isolation, false alarms."""

from __future__ import annotations

import numpy as np
import pytest
from robodiag_fpde.evaluation import interval_truth, score

from robodiag.errors import DataError

EDGES = np.arange(5) * 10  # 4 intervals of 10 samples
COMPONENTS = ("J1", "L2", "P")


def truth(cycles, spans):
    """spans: per cycle a list of (component index, start sample, stop sample)."""
    t = np.zeros((cycles, 40, 3), dtype=bool)
    for c, items in enumerate(spans):
        for k, a, b in items:
            t[c, a:b, k] = True
    return t


def test_interval_truth_sets_and_unscored_events():
    t = truth(1, [[(0, 5, 12), (2, 30, 40)]])
    sets, unscored = interval_truth(t, COMPONENTS, EDGES)
    assert sets[0] == [{"J1"}, {"J1"}, set(), set()]
    assert unscored[0].tolist() == [False, False, False, True]


def test_score_counts_detection_isolation_and_false_alarms():
    t = truth(3, [[(0, 0, 20)], [(1, 10, 40)], []])
    faults = [
        [["J1"], ["J1", "L2"], [], []],      # interval 2 wrongly adds L2
        [[], ["L2"], ["L2", "Mx"], []],     # misses interval 4
        [[], [], ["Myv"], []],              # false alarm on a healthy run
    ]
    out = score(faults, t, COMPONENTS, EDGES, np.array(["j", "l", "none"]), settle=0)
    assert out["healthy_runs"] == 1
    assert out["detection_recall"] == pytest.approx(4 / 5)
    assert out["detection_precision"] == pytest.approx(4 / 5)
    assert out["isolation_accuracy"] == pytest.approx(3 / 4)
    assert out["false_alarm_intervals"] == 1 and out["false_alarm_runs"] == 1
    assert out["by_fault"]["l"]["recall"] == pytest.approx(2 / 3)
    assert out["isolation_misses"] == [
        {"cycle": 0, "interval": 2, "truth": ["J1"], "reported": ["J1", "L2"]}
    ]


def test_settling_interval_after_a_fault_is_neither_required_nor_a_false_alarm():
    t = truth(1, [[(0, 0, 10)]])
    settle = [[["J1"], ["J1"], [], []]]
    assert score(settle, t, COMPONENTS, EDGES, settle=1)["detection_precision"] == 1.0
    assert score(settle, t, COMPONENTS, EDGES, settle=0)["detection_precision"] == 0.5
    wrong = [[["J1"], ["L2"], [], []]]
    assert score(wrong, t, COMPONENTS, EDGES, settle=1)["isolation_accuracy"] == 0.5


def test_score_needs_truth():
    with pytest.raises(DataError, match="no ground truth"):
        score([[[]]], None, (), EDGES)
