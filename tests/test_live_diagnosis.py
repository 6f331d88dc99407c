"""The monitor's resident model: its forests predict through their trees' arrays, giving
scikit-learn's own probabilities bit for bit, for a calibrated pipeline like the fleet
model's; other models are left as they are."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
from robodiag_spc.resident import make_resident
from sklearn.calibration import CalibratedClassifierCV
from sklearn.ensemble import RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler


def _data(rows: int, seed: int) -> tuple[pd.DataFrame, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = pd.DataFrame(rng.normal(size=(rows, 5)), columns=[f"f{k}" for k in range(5)])
    y = np.where(X["f0"] + 0.5 * X["f1"] > 0.3, "friction",
                 np.where(X["f2"] < -0.5, "belt", "normal"))
    return X, y


def test_a_resident_calibrated_forest_gives_the_same_probabilities():
    X, y = _data(150, 0)
    forest = RandomForestClassifier(n_estimators=20, random_state=0, n_jobs=1)
    model = CalibratedClassifierCV(Pipeline([("scale", StandardScaler()), ("forest", forest)]),
                                   method="sigmoid", cv=3, ensemble=True).fit(X, y)
    reference = copy.deepcopy(model)
    assert make_resident(model) == 3  # one forest per calibration fold
    new, _ = _data(60, 1)
    new.iloc[3, 2] = np.nan  # a missing feature goes the way the tree sends it
    np.testing.assert_array_equal(model.predict_proba(new), reference.predict_proba(new))
    assert (model.predict(new) == reference.predict(new)).all()
    one = new.iloc[[7]]
    np.testing.assert_array_equal(model.predict_proba(one), reference.predict_proba(one))


def test_a_resident_bare_forest_with_mixed_leaves_gives_the_same_probabilities():
    """Leaves that hold several classes in weighted shares (not k/20 of a pure tree), compared
    uncalibrated: the sum over trees and its order are what is checked."""
    X, y = _data(300, 3)
    forest = RandomForestClassifier(n_estimators=200, min_samples_leaf=7, max_depth=4,
                                    class_weight="balanced", random_state=1, n_jobs=1).fit(X, y)
    reference = copy.deepcopy(forest)
    assert make_resident(forest) == 1 and "predict_proba" in vars(forest)
    new, _ = _data(80, 4)
    got, want = forest.predict_proba(new), reference.predict_proba(new)
    assert ((want > 0) & (want < 1)).mean() > 0.5  # the leaves are mixed
    np.testing.assert_array_equal(got, want)


def test_models_without_a_forest_are_left_unchanged():
    X, y = _data(80, 2)
    model = LogisticRegression(max_iter=200).fit(X, y)
    assert make_resident(model) == 0
    assert "predict_proba" not in vars(model)
