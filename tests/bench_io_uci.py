"""UCI LP1-LP5 through the diagnosis wing: features chosen by cross-validation only.

For each learning problem P, the feature set is the candidate with the best mean
cross-validated accuracy on the OTHER four problems (leave-one-problem-out), so no instance of
P, in a test fold or not, takes part in choosing P's features. P is then scored by its own
stratified, seeded k-fold CV (`+robot=uci_lpN +stage=evaluate`: k = 5, LP3 3), beside the plain
baseline in the same folds (90 raw values standardised + SVC). Prints the table of docs/results.md.

    python -m pytest tests/bench_io_uci.py -m benchmark -s
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import robodiag

PROBLEMS = ("lp1", "lp2", "lp3", "lp4", "lp5")
#: Candidate feature sets (overrides of the diagnosis wing's features), fixed before any run.
CANDIDATES = {
    "stats4": ["features.stats=[mean,var,min,max]"],
    "stats6": ["features.stats=[mean,std,min,max,rms,ptp]"],
    "stats4+fft2": ["features.stats=[mean,var,min,max]", "+features.fft_channels=[all]",
                    "+features.auto_lines=2"],
}


def evaluate(problem: str, overrides: list[str], run_dir: Path, extra: list[str]) -> dict:
    """The evaluate stage's scores (evaluation.json: accuracy, macro F1, baseline ...)."""
    robodiag.run([f"+robot=uci_{problem}", "+stage=evaluate", "evaluate.plots=false",
                  "evaluate.importance_repeats=0", f"hydra.run.dir={run_dir}", *overrides,
                  *extra])
    found = json.loads((run_dir / "stages" / "evaluate" / "files" / "evaluation.json").read_text())
    return {**found["scores"], "split": found["split"]}


@pytest.mark.benchmark
def test_uci_features_by_leave_one_problem_out_cv(tracking_args, tmp_path):
    extra = [*tracking_args, "quiet=true"]
    scores = {(p, c): evaluate(p, o, tmp_path / f"{p}_{c}", extra)
              for p in PROBLEMS for c, o in CANDIDATES.items()}
    print("\ncandidate CV accuracy per problem (seed 0):")
    for c in CANDIDATES:
        print(f"  {c:12s} " + " ".join(f"{p} {scores[p, c]['accuracy']:.3f}" for p in PROBLEMS))
    rows = []
    for p in PROBLEMS:
        others = [q for q in PROBLEMS if q != p]
        chosen = max(CANDIDATES, key=lambda c: sum(scores[q, c]["accuracy"] for q in others))
        s = scores[p, chosen]
        rows.append((p, chosen, s))
    print("\n| problem | instances | features (chosen on the other four) | accuracy | macro F1 "
          "| raw baseline accuracy | raw baseline macro F1 |")
    print("|---|---|---|---|---|---|---|")
    for p, chosen, s in rows:
        print(f"| {p.upper()} | {int(s['n_test'])} | {chosen} | {s['accuracy']:.3f} | "
              f"{s['macro_f1']:.3f} | {s['baseline_accuracy']:.3f} | "
              f"{s['baseline_macro_f1']:.3f} |")
    for p, _, s in rows:  # the target: above the plain baseline on every problem
        assert s["accuracy"] > s["baseline_accuracy"], p
