"""The kinds the ml plugin declares: each one's interface as a typing.Protocol."""

from __future__ import annotations

from robodiag.registry import kind
from robodiag.validate import check_estimator
from robodiag_ml.classifiers import Classifier
from robodiag_ml.features import FeatureExtractor

kind("features", "named features of labelled operations (fit on training data only)",
     FeatureExtractor)
kind("classifier", "a scikit-learn classifier pipeline, chosen by name", Classifier,
     check=lambda classifier: check_estimator(classifier.pipeline()))
