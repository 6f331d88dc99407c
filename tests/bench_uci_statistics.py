"""UCI LP1-LP5: robodiag's pipeline against the per-channel-statistics random forest.

Each problem's own config (`+robot=uci_lpN +stage=evaluate`) scores robodiag's pipeline (66
channel statistics, classifier chosen by nested cross-validation inside every training fold)
and, in the same outer folds, the baseline `evaluate.baseline=stats_forest` (500 trees on the
same statistics). Prints the docs/uci.md table; asserts robodiag's macro F1 is at least the
baseline's on every problem. A few minutes on 2 cores:

    python -m pytest tests/bench_uci_statistics.py -m benchmark -s
"""

from __future__ import annotations

import json

import pytest

import robodiag

PROBLEMS = ("lp1", "lp2", "lp3", "lp4", "lp5")


@pytest.mark.benchmark
def test_uci_pipeline_at_least_the_statistics_forest(tracking_args, tmp_path):
    rows = {}
    for p in PROBLEMS:
        run_dir = tmp_path / p
        robodiag.run([f"+robot=uci_{p}", "+stage=evaluate", "evaluate.plots=false",
                      f"hydra.run.dir={run_dir}", "quiet=true", *tracking_args])
        found = json.loads((run_dir / "stages" / "evaluate" / "files" / "evaluation.json")
                           .read_text())
        rows[p] = found["scores"]
    print("\n| problem | instances | folds | robodiag accuracy | robodiag macro F1 | "
          "forest accuracy | forest macro F1 |")
    print("|---|---|---|---|---|---|---|")
    for p, s in rows.items():
        print(f"| {p.upper()} | {int(s['n_test'])} | {int(s['folds'])} | {s['accuracy']:.3f} | "
              f"{s['macro_f1']:.3f} | {s['baseline_accuracy']:.3f} | "
              f"{s['baseline_macro_f1']:.3f} |")
    for p, s in rows.items():
        assert s["macro_f1"] >= s["baseline_macro_f1"], p
