"""A diagnosis model fitted on a fleet of units: calibrated classifier + novelty score.

`fit_unit_model` splits the training units into ``folds`` groups (StratifiedGroupKFold on the
unit, stratified by class and severity): the classifier's predictions on each group come from
a fit on the other groups (units it never saw). On those held-out-unit predictions it fits

- the calibration: scikit-learn's ``CalibratedClassifierCV`` (``ensemble=False``: one
  classifier fitted on every training unit, its probabilities mapped per class by a sigmoid or
  isotonic map fitted on the held-out-unit predictions);
- the novelty threshold: ``margin`` x the ``quantile`` of the held-out units' novelty scores
  (`robodiag_ml.novelty`): a new unit's known faults lie beyond the quantile of a few dozen
  units more often than 1 - quantile, the margin keeps them known.

It also returns the held-out-unit scores (accuracy, macro F1, expected calibration error) the
champion alias is judged on. `predict` gives, per operation, the calibrated probabilities
(kinds a joint was never trained with are impossible there), the novelty score and whether it
is unknown.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from robodiag.errors import DataError
from robodiag_ml import novelty
from robodiag_ml.metrics import confusion, macro_f1

ECE_BINS = 10


@dataclass
class FittedUnitModel:
    """The fitted estimator, its novelty model and the held-out-unit scores."""

    estimator: Any  # CalibratedClassifierCV over the classifier pipeline
    novelty: dict[str, Any]  # whiten, curves, threshold
    kind_joints: dict[str, list[int]]
    scores: dict[str, float]
    oof_proba: np.ndarray  # calibrated held-out-unit probabilities of the training rows


def group_splits(kind: np.ndarray, factor: np.ndarray, unit: np.ndarray, folds: int,
                 seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Splits of rows by unit (no unit on both sides), stratified by class and severity."""
    from sklearn.model_selection import StratifiedGroupKFold

    strata = np.array([f"{k}@{f:g}" for k, f in zip(kind, factor, strict=True)])
    splitter = StratifiedGroupKFold(n_splits=folds, shuffle=True, random_state=seed)
    return [(tr, te) for tr, te in splitter.split(np.zeros(len(unit)), strata, unit)]


def expected_calibration_error(proba: np.ndarray, correct: np.ndarray,
                               bins: int = ECE_BINS) -> float:
    """ECE: the share-weighted gap between confidence (max probability) and accuracy."""
    conf = proba.max(axis=1)
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.digitize(conf, edges[1:-1]), 0, bins - 1)
    total = 0.0
    for b in range(bins):
        rows = which == b
        if rows.any():
            total += rows.mean() * abs(conf[rows].mean() - correct[rows].mean())
    return float(total)


def _masked(proba: np.ndarray, classes: list[str], joint: np.ndarray,
            kind_joints: dict[str, list[int]]) -> np.ndarray:
    """Probabilities with the kinds a joint was never trained with set to 0 (renormalised)."""
    allowed = np.array([[j in kind_joints.get(c, []) for c in classes] for j in joint],
                       dtype=float).reshape(len(joint), len(classes))
    p = proba * allowed
    total = p.sum(axis=1, keepdims=True)
    return np.where(total > 0, p / np.where(total > 0, total, 1.0), proba)


def calibrated_proba(estimator: Any, fold_model: Any, X: Any) -> np.ndarray:
    """Probabilities of rows `X` by `fold_model` through the calibration maps of a fitted
    ``CalibratedClassifierCV`` (``ensemble=False``): its calibrated classifier with the
    fold's own fit in place of the one on every unit."""
    import copy

    calibrated = copy.copy(estimator.calibrated_classifiers_[0])
    calibrated.estimator = fold_model
    return np.asarray(calibrated.predict_proba(X))


def fit_unit_model(X: Any, signal_cols: list[str], kind: np.ndarray, joint: np.ndarray,
                   factor: np.ndarray, unit: np.ndarray, make_classifier: Callable[[], Any],
                   folds: int, method: str, quantile: float, margin: float, seed: int
                   ) -> FittedUnitModel:
    """Fit the classifier, its calibration and the novelty threshold on units held out."""
    from sklearn.calibration import CalibratedClassifierCV

    splits = group_splits(kind, factor, unit, folds, seed)
    oof_scores = np.zeros(len(kind))
    S = np.asarray(X[signal_cols], dtype=float)
    fold_models = []
    for tr, te in splits:
        fold_models.append(make_classifier().fit(X.iloc[tr], kind[tr]))
        curves = novelty.fit_curves(S[tr], kind[tr], joint[tr], factor[tr])
        oof_scores[te] = novelty.scores(curves, S[te], joint[te])
    estimator = CalibratedClassifierCV(make_classifier(), method=method, cv=splits,
                                       ensemble=False).fit(X, kind)
    est_classes = [str(c) for c in estimator.classes_]
    kind_joints = {c: sorted({int(j) for j in joint[kind == c]}) for c in est_classes}
    oof = np.zeros((len(kind), len(est_classes)))
    for (_, te), model in zip(splits, fold_models, strict=True):
        if [str(c) for c in model.classes_] != est_classes:
            raise DataError("a group of training units lacks a class; give every unit every "
                            "class (fleet) or use fewer train.calibration_folds")
        oof[te] = calibrated_proba(estimator, model, X.iloc[te])
    oof = _masked(oof, est_classes, joint, kind_joints)
    pred = np.asarray(est_classes)[oof.argmax(axis=1)]
    matrix = confusion(kind, pred, est_classes)
    threshold = margin * float(np.quantile(oof_scores, quantile))
    model = novelty.fit_curves(S, kind, joint, factor)
    model["threshold"] = threshold
    scores = {"accuracy": float(np.trace(matrix) / matrix.sum()), "macro_f1": macro_f1(matrix),
              "ece": expected_calibration_error(oof, pred == kind),
              "unknown_rate": float((oof_scores > threshold).mean())}
    return FittedUnitModel(estimator, model, kind_joints, scores, oof)


def predict(estimator: Any, novelty_model: dict[str, Any], kind_joints: dict[str, list[int]],
            X: Any, signal_cols: list[str], joint: np.ndarray
            ) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """(classes, calibrated probabilities, novelty scores, unknown flags) of rows `X`."""
    classes = [str(c) for c in estimator.classes_]
    proba = _masked(np.asarray(estimator.predict_proba(X)), classes, joint, kind_joints)
    score = novelty.scores(novelty_model, np.asarray(X[signal_cols], dtype=float), joint)
    return classes, proba, score, score > float(novelty_model["threshold"])
