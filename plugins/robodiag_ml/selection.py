"""Model choice inside the training data (``classifier`` kind ``nested_selection``).

``candidates`` are classifier configs (``{name: random_forest, n_estimators: 500}``, ...). The
pipeline is a scikit-learn GridSearchCV over them: fitted on a training set, it scores every
candidate by a seeded stratified ``inner_folds``-fold cross-validation of that set alone
(``scoring``, default macro F1), refits the best on the whole set and predicts with it. Inside
``ml.evaluate``'s folds this is nested cross-validation: the test fold never takes part in the
choice. Ties go to the earlier candidate.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from robodiag.errors import ConfigError
from robodiag.registry import component, create_from_config

SCORINGS = ("f1_macro", "accuracy", "balanced_accuracy")


@component("classifier", "nested_selection")
class NestedSelection:
    """The candidate with the best inner cross-validated score on the training data."""

    def __init__(self, candidates: list | None = None, inner_folds: int = 3,
                 scoring: str = "f1_macro", seed: int = 0) -> None:
        self.candidates = candidates or []
        self.inner_folds = inner_folds
        self.scoring = scoring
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

    def pipeline(self) -> Any:
        from sklearn.model_selection import GridSearchCV, StratifiedKFold
        from sklearn.pipeline import Pipeline

        self.validate_config()
        models = [c.pipeline() for c in self._built()]
        inner = StratifiedKFold(n_splits=self.inner_folds, shuffle=True, random_state=self.seed)
        search = GridSearchCV(Pipeline([("model", models[0])]),
                              [{"model": [m]} for m in models], cv=inner,
                              scoring=self.scoring, refit=True, n_jobs=1, error_score="raise")
        return Pipeline([("select", search)])
