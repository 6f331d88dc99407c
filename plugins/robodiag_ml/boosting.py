"""Gradient boosting (``classifier`` kind ``gradient_boosting``): scikit-learn's
GradientBoostingClassifier in a Pipeline, seeded (no scaling: trees need none)."""

from __future__ import annotations

from typing import Any

from robodiag.registry import component


@component("classifier", "gradient_boosting")
class GradientBoosting:
    """Gradient-boosted decision trees (one regression tree per class and stage)."""

    def __init__(self, n_estimators: int = 200, learning_rate: float = 0.1, max_depth: int = 3,
                 subsample: float = 1.0, min_samples_leaf: int = 1, seed: int = 0) -> None:
        self.n_estimators = n_estimators
        self.learning_rate = learning_rate
        self.max_depth = max_depth
        self.subsample = subsample
        self.min_samples_leaf = min_samples_leaf
        self.seed = seed

    def pipeline(self) -> Any:
        from sklearn.ensemble import GradientBoostingClassifier
        from sklearn.pipeline import Pipeline

        boost = GradientBoostingClassifier(
            n_estimators=self.n_estimators, learning_rate=self.learning_rate,
            max_depth=self.max_depth, subsample=self.subsample,
            min_samples_leaf=self.min_samples_leaf, random_state=self.seed)
        return Pipeline([("boost", boost)])
