"""A classifier whose fitted state holds a type that is not scikit-learn's (for the model-trust
tests): what a third-party library's estimator looks like to robodiag's model store."""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin


class Centroids:
    """The fitted state: one centre per class."""

    def __init__(self, classes: np.ndarray, centres: np.ndarray) -> None:
        self.classes = classes
        self.centres = centres


class NearestCentroidToy(ClassifierMixin, BaseEstimator):
    """Nearest class centre; its fitted ``state_`` is a :class:`Centroids`."""

    def fit(self, X, y):
        X, y = np.asarray(X, float), np.asarray(y)
        classes = np.unique(y)
        self.state_ = Centroids(classes, np.stack([X[y == c].mean(axis=0) for c in classes]))
        self.classes_ = classes
        return self

    def predict(self, X):
        d = ((np.asarray(X, float)[:, None, :] - self.state_.centres[None]) ** 2).sum(axis=2)
        return self.state_.classes[d.argmin(axis=1)]


#: What a component building this classifier declares (``fitted_types``).
FITTED_TYPES = ("toy_estimators.NearestCentroidToy", "toy_estimators.Centroids")
