"""Classifiers (``classifier`` kind): scikit-learn Pipelines built from config parameters.

Each component's ``pipeline()`` returns a new, unfitted ``sklearn.pipeline.Pipeline`` whose
steps are scikit-learn's own estimators (so the model is stored as skops, never a pickle):

- ``svm_ovo``: StandardScaler + SVC(decision_function_shape='ovo'): p(p-1)/2 pair classifiers,
  max-wins vote (paper 001 §3.2.3); :func:`pair_decisions` gives each pair's vote;
- ``random_forest``, ``knn`` (with StandardScaler), ``logistic`` (with StandardScaler).
"""

from __future__ import annotations

from itertools import combinations
from typing import Any, Protocol

import numpy as np

from robodiag.registry import component


class Classifier(Protocol):
    """The ``classifier`` kind: config parameters in, an unfitted scikit-learn Pipeline out."""

    def pipeline(self) -> Any: ...


@component("classifier", "svm_ovo")
class SvmOvo:
    """Standardisation + one-vs-one SVC (max-wins vote), per-pair votes available."""

    def __init__(self, C: float = 10.0, kernel: str = "rbf", gamma: str | float = "scale",
                 degree: int = 3, class_weight: str | None = None) -> None:
        self.C = C
        self.kernel = kernel
        self.gamma = gamma
        self.degree = degree
        self.class_weight = class_weight

    def pipeline(self) -> Any:
        from sklearn.pipeline import Pipeline
        from sklearn.preprocessing import StandardScaler
        from sklearn.svm import SVC

        svc = SVC(C=self.C, kernel=self.kernel, gamma=self.gamma, degree=self.degree,
                  class_weight=self.class_weight, decision_function_shape="ovo")
        return Pipeline([("scale", StandardScaler()), ("svc", svc)])


@component("classifier", "random_forest")
class RandomForest:
    """Random forest (scikit-learn), seeded."""

    def __init__(self, n_estimators: int = 200, max_depth: int | None = None,
                 min_samples_leaf: int = 1, seed: int = 0) -> None:
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf
        self.seed = seed

    def pipeline(self) -> Any:
        from sklearn.ensemble import RandomForestClassifier
        from sklearn.pipeline import Pipeline

        forest = RandomForestClassifier(n_estimators=self.n_estimators, max_depth=self.max_depth,
                                        min_samples_leaf=self.min_samples_leaf,
                                        random_state=self.seed, n_jobs=1)
        return Pipeline([("forest", forest)])


@component("classifier", "knn")
class Knn:
    """Standardisation + k nearest neighbours."""

    def __init__(self, n_neighbors: int = 5, weights: str = "uniform") -> None:
        self.n_neighbors = n_neighbors
        self.weights = weights

    def pipeline(self) -> Any:
        from sklearn.neighbors import KNeighborsClassifier
        from sklearn.pipeline import Pipeline
        from sklearn.preprocessing import StandardScaler

        knn = KNeighborsClassifier(n_neighbors=self.n_neighbors, weights=self.weights)
        return Pipeline([("scale", StandardScaler()), ("knn", knn)])


@component("classifier", "logistic")
class Logistic:
    """Standardisation + multinomial logistic regression."""

    def __init__(self, C: float = 1.0, max_iter: int = 2000) -> None:
        self.C = C
        self.max_iter = max_iter

    def pipeline(self) -> Any:
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import Pipeline
        from sklearn.preprocessing import StandardScaler

        return Pipeline([("scale", StandardScaler()),
                         ("logistic", LogisticRegression(C=self.C, max_iter=self.max_iter))])


def pair_decisions(model: Any, X: Any) -> dict[tuple[str, str], np.ndarray] | None:
    """Per pair (a, b) of classes: the class each pair classifier votes for, per row of X.

    Only for one-vs-one SVMs (``decision_function_shape='ovo'``); None for other models.
    Pair order is libsvm's: (0, 1), (0, 2), ..., (1, 2), ...; a positive decision votes for
    the first class of the pair.
    """
    final = model[-1] if hasattr(model, "steps") else model
    if getattr(final, "decision_function_shape", None) != "ovo":
        return None
    classes = [str(c) for c in model.classes_]
    values = np.asarray(model.decision_function(X))
    if len(classes) == 2:
        values = values.reshape(-1, 1)
    out = {}
    for col, (i, j) in enumerate(combinations(range(len(classes)), 2)):
        out[(classes[i], classes[j])] = np.where(values[:, col] > 0, classes[i], classes[j])
    return out


def votes(model: Any, X: Any) -> np.ndarray | None:
    """Max-wins votes per row and class (model.classes_ order), or None without pair votes."""
    pairs = pair_decisions(model, X)
    if pairs is None:
        return None
    classes = [str(c) for c in model.classes_]
    counts = np.zeros((len(X), len(classes)), dtype=np.int64)
    for winner in pairs.values():
        for k, c in enumerate(classes):
            counts[:, k] += winner == c
    return counts
