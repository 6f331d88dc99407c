"""Scoring FPDE fault reports against the twin's per-sample ground truth, per interval."""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag.errors import DataError

#: Truth components FPDE is meant to isolate; others (payload P, collision C) are not scored.
PHYSICAL = ("J", "L", "S:")


def _physical(name: str) -> bool:
    return name.startswith(PHYSICAL)


def interval_truth(
    truth: np.ndarray, components: tuple[str, ...], edges: np.ndarray
) -> tuple[list[list[set[str]]], np.ndarray]:
    """Per cycle and interval: the set of physical components active in any of its samples,
    and a (C, N) mask of intervals touched by an unscored event (payload, collision)."""
    n_int = len(edges) - 1
    per = np.logical_or.reduceat(truth, np.asarray(edges[:-1], dtype=np.intp), axis=1)
    scored = np.array([_physical(c) for c in components], dtype=bool)
    other = (per & ~scored).any(axis=2) if components else np.zeros(per.shape[:2], bool)
    sets = [[{components[k] for k in np.flatnonzero(per[c, j] & scored)} for j in range(n_int)]
            for c in range(per.shape[0])]
    return sets, other


def score(
    faults: list[list[list[str]]],
    truth: np.ndarray | None,
    components: tuple[str, ...],
    edges: np.ndarray,
    labels: np.ndarray | None = None,
    settle: int = 1,
) -> dict[str, Any]:
    """Detection precision/recall, isolation accuracy and false alarms, per interval.

    An interval is detected when anything is reported (modelling errors included). It is
    isolated correctly when the reported J/L/S components include every true one and nothing
    else. The `settle` intervals after a fault ends may still show its effect (the servo
    settles): a report there is neither a false alarm nor required, and it must name only that
    fault's components. Healthy cycles are those whose truth is empty throughout.
    """
    if truth is None:
        raise DataError(
            "the scenarios recording has no ground truth (Recording.truth); evaluate needs the "
            "twin's injected-fault truth per sample"
        )
    sets, unscored = interval_truth(truth, components, edges)
    n_cyc, n_int = len(sets), len(edges) - 1
    if len(faults) != n_cyc:
        raise DataError(f"{len(faults)} diagnosed cycles for {n_cyc} truth cycles")
    lenient = [[set().union(*cyc[max(0, j - settle) : j + 1]) for j in range(n_int)]
               for cyc in sets]
    pred_any = np.array([[bool(f) for f in cyc] for cyc in faults])
    true_any = np.array([[bool(s) for s in cyc] for cyc in sets])
    true_ext = np.array([[bool(s) for s in cyc] for cyc in lenient])

    def right(c: int, j: int) -> bool:
        got = {x for x in faults[c][j] if _physical(x)}
        return sets[c][j] <= got <= lenient[c][j] and bool(got)

    correct = np.array([[right(c, j) for j in range(n_int)] for c in range(n_cyc)])
    scored = ~unscored
    tp = pred_any & true_ext & scored
    fp = pred_any & ~true_ext & scored
    fn = ~pred_any & true_any & scored
    healthy = np.asarray(~true_any.any(axis=1) & ~unscored.any(axis=1))

    def ratio(a: int, b: int) -> float:
        return float(a) / b if b else float("nan")

    out: dict[str, Any] = {
        "scenarios": n_cyc,
        "healthy_runs": int(healthy.sum()),
        "faulty_intervals_true": int((true_any & scored).sum()),
        "detection_precision": ratio(tp.sum(), tp.sum() + fp.sum()),
        "detection_recall": ratio((tp & true_any).sum(), (tp & true_any).sum() + fn.sum()),
        "isolation_accuracy": ratio((tp & correct).sum(), tp.sum()),
        "false_alarm_intervals": int((pred_any & healthy[:, None]).sum()),
        "false_alarm_runs": int((pred_any.any(axis=1) & healthy).sum()),
        "fault_runs_detected": ratio(
            (pred_any.any(axis=1) & ~healthy).sum(), (~healthy).sum()
        ),
    }
    if labels is not None:
        names = np.asarray(labels).astype(str)
        by_label = {}
        for name in sorted(set(names)):
            rows = names == name
            t, found = tp[rows], (tp & true_any)[rows]
            by_label[name] = {
                "cycles": int(rows.sum()),
                "recall": ratio(found.sum(), found.sum() + fn[rows].sum()),
                "isolation_accuracy": ratio((t & correct[rows]).sum(), t.sum()),
                "false_positive_intervals": int(fp[rows].sum()),
            }
        out["by_fault"] = by_label
    misses = []
    for c, j in np.argwhere(tp & ~correct)[:20]:
        misses.append({"cycle": int(c), "interval": int(j) + 1, "truth": sorted(sets[c][j]),
                       "reported": list(faults[c][j])})
    out["isolation_misses"] = misses
    return out
