"""Contract checks of the ml plugin's kinds (``robodiag.testing.check_contract`` runs them on
every registered ``features`` and ``classifier`` component, third-party ones included)."""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np

from robodiag.testing import contract, store_round_trip, synthetic_operations


def _frame(values: np.ndarray, names: list[str]) -> Any:
    import pandas as pd

    return pd.DataFrame(values, columns=names)


@contract("features")
def check_features(extractor: Any) -> None:
    """Fit on labelled synthetic operations; one named, finite column per feature; its fitted
    state survives JSON (as the model's tag stores it) and gives the same features."""
    rec, y = synthetic_operations(per_class=6)
    # diagnostic operations of one unit's joint 5, its first healthy ones the commissioning
    # reference that unit-relative features are taken against
    rec.labels["unit"] = np.zeros(rec.n_cycles, dtype=np.int64)
    rec.labels["joint"] = np.full(rec.n_cycles, 5, dtype=np.int64)
    role = np.full(rec.n_cycles, "current")
    role[:3] = "reference"
    rec.labels["role"] = role
    fresh = copy.deepcopy(extractor)
    fitted = extractor.fit(rec, y)
    names = list(fitted.feature_names_)
    values = np.asarray(fitted.transform(rec), float)
    assert values.shape == (rec.n_cycles, len(names)) and len(set(names)) == len(names), (
        f"{type(extractor).__name__}: {values.shape} features for {len(names)} names")
    assert np.isfinite(values).all(), f"{type(extractor).__name__}: non-finite features"
    state = json.loads(json.dumps(fitted.fitted_state()))
    again = fresh.with_state(state)
    np.testing.assert_allclose(np.asarray(again.transform(rec), float), values, rtol=1e-12)


@contract("classifier")
def check_classifier(component: Any) -> None:
    """Its pipeline fits per-channel statistics of labelled synthetic operations, goes through
    the model store (skops, robodiag's trust rules) and predicts the same classes after."""
    rec, y = synthetic_operations(per_class=12)
    stats = np.concatenate([rec.data.mean(axis=1), rec.data.std(axis=1)], axis=1)
    names = [f"{c}.{s}" for s in ("mean", "std") for c in rec.channel_names]
    X = _frame(stats, names)
    model = component.pipeline().fit(X, y)
    predicted = np.asarray(model.predict(X)).astype(str)
    assert set(predicted) <= set(y), f"{type(component).__name__} predicts unknown classes"
    assert (predicted == y).mean() > 0.5, (
        f"{type(component).__name__}: training accuracy {(predicted == y).mean():.2f} on three "
        "well-separated synthetic classes")
    back = store_round_trip(model)
    np.testing.assert_array_equal(np.asarray(back.predict(X)).astype(str), predicted)
