"""A loaded classifier made resident: predictions of a few rows at a time without the
per-tree dispatch of scikit-learn's forests (each tree's arrays are walked directly).

A random forest's ``predict_proba`` validates its input once, then, for each of its trees,
goes through joblib's dispatch, the tree's own validation and its tags: ~0.1 ms of Python per
tree, 20-30 ms for 200 trees on one row, which a monitor would pay on every alarm. Here the
forest validates the input once and each tree's compiled ``tree_.predict`` is called
directly, summed in the same order as scikit-learn does: the same probabilities, bit for bit
(``tests/test_live_diagnosis.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

#: attributes through which a fitted model holds the estimators it is built from
_INNER = ("calibrated_classifiers_", "estimator", "steps", "estimators_", "best_estimator_")


def _forest_proba(forest: Any) -> Callable[[Any], np.ndarray]:
    """``forest.predict_proba`` without the per-tree dispatch (single-output forests)."""
    trees = [tree.tree_ for tree in forest.estimators_]
    n_classes = int(forest.n_classes_)
    count = float(len(trees))

    def predict_proba(X: Any) -> np.ndarray:
        X = forest._validate_X_predict(X)  # names, finite, float32: once for all trees
        total = np.zeros((X.shape[0], n_classes), dtype=np.float64)
        for tree in trees:
            total += tree.predict(X)[:, :n_classes]
        total /= count
        return total

    return predict_proba


def _is_forest(obj: Any) -> bool:
    from sklearn.ensemble._forest import ForestClassifier

    return (isinstance(obj, ForestClassifier) and getattr(obj, "n_outputs_", 0) == 1
            and hasattr(obj, "estimators_"))


def make_resident(model: Any) -> int:
    """Give every single-output forest classifier inside `model` the direct predictor
    (in place: `model` is this process's own copy); the number of forests changed."""
    changed = 0
    seen: set[int] = set()
    stack = [model]
    while stack:
        obj = stack.pop()
        if id(obj) in seen or obj is None:
            continue
        seen.add(id(obj))
        if isinstance(obj, (list, tuple)):
            stack.extend(obj)
            continue
        if _is_forest(obj):
            obj.predict_proba = _forest_proba(obj)
            changed += 1
            continue
        for name in _INNER:
            inner = getattr(obj, name, None)
            if isinstance(inner, (list, tuple)) or hasattr(inner, "predict_proba"):
                stack.append(inner)
    return changed
