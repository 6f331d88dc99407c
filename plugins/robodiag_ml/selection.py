"""Model choice inside the training data (``classifier`` kind ``nested_selection``).

``candidates`` are classifier configs (``{name: random_forest, n_estimators: 500}``, ...). The
pipeline is a scikit-learn GridSearchCV over them: fitted on a training set, it scores every
candidate by a seeded stratified ``inner_folds``-fold cross-validation of that set alone
(``scoring``, default macro F1), refits the chosen one on the whole set and predicts with it.
Inside ``ml.evaluate``'s folds this is nested cross-validation: the test fold never takes part
in the choice. ``rule``: ``best`` takes the highest mean inner score (ties: the earlier
candidate); ``one_standard_error`` (default) the earliest candidate whose mean lies within one
standard error of the best one's, so a later candidate must beat the earlier ones by more than
the inner folds' noise. List the candidate to keep unless beaten first.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from robodiag.errors import ConfigError
from robodiag.registry import component, create_from_config

SCORINGS = ("f1_macro", "accuracy", "balanced_accuracy")
#: the default candidates: a 500-tree random forest, then gradient-boosted trees (each with its
#: own defaults otherwise); the forest is kept unless the trees beat it by more than the noise
CANDIDATES: tuple[dict[str, Any], ...] = (
    {"name": "random_forest", "n_estimators": 500},
    {"name": "gradient_boosting"},
)
RULES = ("best", "one_standard_error")


def within_one_standard_error(cv_results: Mapping[str, Any]) -> int:
    """Index of the earliest candidate whose mean inner score is within one standard error
    (std / sqrt(folds)) of the best mean (GridSearchCV's ``refit`` callable)."""
    import numpy as np

    mean = np.asarray(cv_results["mean_test_score"], float)
    folds = sum(1 for key in cv_results if key.startswith("split") and key.endswith("_test_score"))
    error = np.asarray(cv_results["std_test_score"], float) / np.sqrt(max(folds, 1))
    best = int(np.argmax(mean))
    return int(np.flatnonzero(mean >= mean[best] - error[best])[0])


@component("classifier", "nested_selection")
class NestedSelection:
    """The candidate with the best inner cross-validated score on the training data."""

    #: The functions a fitted search refers to (its refit rule and its scorers' metrics), so
    #: that the model store keeps and loads it.
    fitted_types = (
        "robodiag_ml.selection.within_one_standard_error",
        "sklearn.metrics._classification.f1_score",
        "sklearn.metrics._classification.accuracy_score",
        "sklearn.metrics._classification.balanced_accuracy_score",
    )

    def __init__(self, candidates: Any = CANDIDATES, inner_folds: int = 3,
                 scoring: str = "f1_macro", rule: str = "one_standard_error",
                 seed: int = 0) -> None:
        self.candidates = [dict(c) if isinstance(c, Mapping) else c for c in candidates] if (
            isinstance(candidates, (list, tuple))) else candidates
        self.inner_folds = inner_folds
        self.scoring = scoring
        self.rule = rule
        self.seed = seed

    def _built(self) -> list[Any]:
        if not isinstance(self.candidates, list) or len(self.candidates) < 2:
            raise ConfigError("classifier.candidates: give at least two classifier configs, "
                              "e.g. [{name: random_forest}, {name: gradient_boosting}]")
        built = []
        for k, spec in enumerate(self.candidates):
            where = f"classifier.candidates[{k}]"
            if not isinstance(spec, Mapping) or spec.get("name") == "nested_selection":
                raise ConfigError(f"{where}: give a classifier config {{name: <classifier>, "
                                  f"...}} other than nested_selection, got {spec!r}")
            built.append(create_from_config("classifier", dict(spec), where))
        return built

    def validate_config(self) -> None:
        """ConfigError for bad candidates, folds or scoring, before anything runs."""
        self._built()
        if isinstance(self.inner_folds, bool) or not isinstance(self.inner_folds, int) or (
            self.inner_folds < 2
        ):
            raise ConfigError(f"classifier.inner_folds must be an integer >= 2, got "
                              f"{self.inner_folds!r}")
        if self.scoring not in SCORINGS:
            raise ConfigError(f"classifier.scoring '{self.scoring}' is unknown; choose "
                              f"{', '.join(SCORINGS)}")
        if self.rule not in RULES:
            raise ConfigError(f"classifier.rule '{self.rule}' is unknown; choose "
                              f"{', '.join(RULES)}")

    def pipeline(self) -> Any:
        from sklearn.model_selection import GridSearchCV, StratifiedKFold
        from sklearn.pipeline import Pipeline

        self.validate_config()
        models = [c.pipeline() for c in self._built()]
        inner = StratifiedKFold(n_splits=self.inner_folds, shuffle=True, random_state=self.seed)
        search = GridSearchCV(Pipeline([("model", models[0])]),
                              [{"model": [m]} for m in models], cv=inner,
                              scoring=self.scoring, n_jobs=1, error_score="raise",
                              refit=True if self.rule == "best" else within_one_standard_error)
        return Pipeline([("select", search)])
