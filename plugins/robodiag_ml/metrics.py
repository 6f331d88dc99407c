"""Scores of a classification: accuracy, macro F1, overall and per-pair confusion matrices."""

from __future__ import annotations

from itertools import combinations
from typing import Any

import numpy as np


def confusion(y_true: np.ndarray, y_pred: np.ndarray, classes: list[str]) -> np.ndarray:
    """Counts (actual class row, predicted class column) in `classes` order."""
    index = {c: k for k, c in enumerate(classes)}
    out = np.zeros((len(classes), len(classes)), dtype=np.int64)
    np.add.at(out, (np.array([index[c] for c in y_true]), np.array([index[c] for c in y_pred])),
              1)
    return out


def macro_f1(matrix: np.ndarray) -> float:
    """Unweighted mean over classes of F1 = 2 TP / (2 TP + FP + FN)."""
    tp = np.diag(matrix).astype(float)
    fp = matrix.sum(axis=0) - tp
    fn = matrix.sum(axis=1) - tp
    denom = 2 * tp + fp + fn
    f1 = np.divide(2 * tp, denom, out=np.ones_like(tp), where=denom > 0)
    return float(f1.mean())


def pair_matrices(y_true: np.ndarray, y_pred: np.ndarray, classes: list[str],
                  pair_votes: dict[tuple[str, str], np.ndarray] | None) -> dict[str, Any]:
    """Per pair (a, b): the 2x2 matrix of the test operations of a and b (paper Tables 4-6).

    With one-vs-one pair classifiers (`pair_votes`), each pair's own vote is counted, as in
    the paper. Otherwise the final predictions of those operations are used, and predictions of
    a third class are counted under ``other`` (``matrix`` stays 2x2).
    """
    out = {}
    for a, b in combinations(classes, 2):
        rows = np.isin(y_true, [a, b])
        if pair_votes is not None:
            pred = (pair_votes[(a, b)] if (a, b) in pair_votes else pair_votes[(b, a)])[rows]
        else:
            pred = y_pred[rows]
        truth = y_true[rows]
        matrix = [[int(((truth == r) & (pred == c)).sum()) for c in (a, b)] for r in (a, b)]
        other = [int(((truth == r) & ~np.isin(pred, [a, b])).sum()) for r in (a, b)]
        total = int(rows.sum())
        out[f"{a}_vs_{b}"] = {
            "classes": [a, b],
            "matrix": matrix,
            "other": other,
            "accuracy": (matrix[0][0] + matrix[1][1]) / total if total else float("nan"),
            "source": "pair classifier" if pair_votes is not None else "final prediction",
        }
    return out


def matrix_text(title: str, classes: list[str], matrix: Any) -> str:
    """A confusion matrix as aligned text (rows actual, columns predicted)."""
    width = max(len(c) for c in classes) + 9
    lines = [title, " " * width + "".join(f"pred {c:<{max(len(c), 4)}} " for c in classes)]
    for c, row in zip(classes, matrix, strict=True):
        cells = "".join(f"{v:<{max(len(k), 4) + 6}}" for v, k in zip(row, classes, strict=True))
        lines.append(f"actual {c:<{width - 7}}{cells}")
    return "\n".join(lines)


def matrix_csv(classes: list[str], matrix: Any) -> str:
    lines = ["actual\\predicted," + ",".join(classes)]
    lines += [f"{c}," + ",".join(str(int(v)) for v in row)
              for c, row in zip(classes, matrix, strict=True)]
    return "\n".join(lines) + "\n"
