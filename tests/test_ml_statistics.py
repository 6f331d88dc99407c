"""Per-channel statistics, gradient boosting and nested model selection (robodiag_ml)."""

from __future__ import annotations

import numpy as np
import pytest
import robodiag_ml.plugin  # noqa: F401

from robodiag.errors import ConfigError
from robodiag.recording import ChannelSpec, Recording, make_labels
from robodiag.registry import create, create_from_config


def force_log(values: np.ndarray, labels: list[str] | None = None) -> Recording:
    """(operations, samples, channels) force values as a Recording, 21 ms apart."""
    specs = tuple(ChannelSpec(f"F{k}", "force", None, "raw") for k in range(values.shape[2]))
    n = values.shape[0]
    return Recording(data=values, channels=specs, sample_time=0.021,
                     labels=make_labels(n, condition=labels or ["normal"] * n),
                     meta={"source": "synthetic"}).validate()


def test_statistics_match_scipy_per_channel():
    from scipy import stats

    x = np.random.default_rng(0).normal(size=(4, 15, 2)) ** 3
    x[:, :, 1] += 0.5 * np.arange(15)  # a trend on the second channel
    rec = force_log(x)
    extractor = create("features", "channel_statistics").fit(rec)
    got = extractor.transform(rec).reshape(4, 2, -1)
    names = extractor.feature_names_
    assert names[:3] == ["F0.mean", "F0.std", "F0.min"] and names[-1] == "F1.last"
    assert len(names) == 22
    col = {s: k for k, s in enumerate(extractor.stats)}
    np.testing.assert_allclose(got[..., col["skew"]], stats.skew(x, axis=1))
    np.testing.assert_allclose(got[..., col["kurtosis"]], stats.kurtosis(x, axis=1))
    t = np.arange(15) * 0.021
    slopes = [[stats.linregress(t, x[i, :, c]).slope for c in range(2)] for i in range(4)]
    np.testing.assert_allclose(got[..., col["slope"]], slopes)
    np.testing.assert_allclose(got[..., col["first"]], x[:, 0])
    np.testing.assert_allclose(got[..., col["last"]], x[:, -1])
    np.testing.assert_allclose(got[..., col["ptp"]], np.ptp(x, axis=1))


def test_constant_channel_has_zero_skew_and_kurtosis():
    rec = force_log(np.full((2, 15, 1), 7.0))
    values = create("features", "channel_statistics", stats=["skew", "kurtosis", "slope"]).fit(
        rec).transform(rec)
    np.testing.assert_allclose(values, 0.0, atol=1e-12)


def test_state_round_trip_and_bad_config():
    rec = force_log(np.random.default_rng(1).normal(size=(3, 15, 3)))
    fitted = create("features", "channel_statistics", channels=["F2", "F0"]).fit(rec)
    again = create("features", "channel_statistics", channels=["F2", "F0"]).with_state(
        fitted.fitted_state())
    assert again.feature_names_ == fitted.feature_names_ and fitted.feature_names_[0] == "F2.mean"
    np.testing.assert_array_equal(again.transform(rec), fitted.transform(rec))
    with pytest.raises(ConfigError, match="unknown statistic 'median'; choose from mean"):
        create("features", "channel_statistics", stats=["median"]).validate_config()


def separable(n: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.repeat(["a", "b", "c"], n // 3)
    X = rng.normal(size=(n, 4))
    X[:, 0] += (y == "b") * 3.0
    X[:, 1] += (y == "c") * 3.0
    return X, y


def test_gradient_boosting_learns_a_separable_problem():
    X, y = separable()
    model = create("classifier", "gradient_boosting", n_estimators=50).pipeline().fit(X, y)
    Xt, yt = separable(seed=1)
    assert (model.predict(Xt) == yt).mean() > 0.9


def test_nested_selection_chooses_inside_the_training_data():
    X, y = separable()
    chooser = create("classifier", "nested_selection", candidates=[
        {"name": "logistic", "C": 1e-6},  # all but constant: cannot separate the classes
        {"name": "random_forest", "n_estimators": 50}])
    model = chooser.pipeline().fit(X, y)
    search = model[-1]
    assert search.best_index_ == 1  # chosen by the inner folds of the training data
    assert len(search.cv_results_["split0_test_score"]) == 2 and search.cv.n_splits == 3
    Xt, yt = separable(seed=1)
    assert (model.predict(Xt) == yt).mean() > 0.9


@pytest.mark.parametrize("params, message", [
    ({"candidates": [{"name": "random_forest"}]}, "at least two classifier configs"),
    ({"candidates": [{"name": "random_forest"}, {"name": "nested_selection"}]},
     r"candidates\[1\]: give a classifier config"),
    ({"candidates": [{"name": "random_forest"}, {"name": "knn"}], "inner_folds": 1},
     "inner_folds must be an integer >= 2"),
    ({"candidates": [{"name": "random_forest"}, {"name": "knn"}], "scoring": "auc"},
     "scoring 'auc' is unknown"),
])
def test_nested_selection_bad_config_is_one_config_error(params, message):
    with pytest.raises(ConfigError, match=message):
        create_from_config("classifier", {"name": "nested_selection", **params}).validate_config()


def test_forest_baseline_uses_every_statistic_of_every_channel():
    from robodiag_ml.statistics import forest_baseline

    rec = force_log(np.random.default_rng(2).normal(size=(5, 15, 6)))
    values, model, what = forest_baseline(rec)
    assert values.shape == (5, 66) and "500 trees" in what and "F5" in what
    assert model().n_estimators == 500 and model().random_state == 0


def test_one_standard_error_rule_keeps_the_earlier_candidate_unless_clearly_beaten():
    from robodiag_ml.selection import within_one_standard_error

    def results(means, stds):
        return {"mean_test_score": means, "std_test_score": stds,
                "split0_test_score": means, "split1_test_score": means,
                "split2_test_score": means, "split3_test_score": means}

    # 4 inner folds: the best's standard error is std / 2
    assert within_one_standard_error(results([0.80, 0.84], [0.1, 0.1])) == 0  # 0.04 < 0.05
    assert within_one_standard_error(results([0.80, 0.86], [0.1, 0.1])) == 1  # 0.06 > 0.05
    assert within_one_standard_error(results([0.70, 0.90, 0.88], [0.0, 0.1, 0.0])) == 1
    with pytest.raises(ConfigError, match="rule 'median' is unknown"):
        create_from_config("classifier", {"name": "nested_selection", "rule": "median",
                                          "candidates": [{"name": "random_forest"},
                                                         {"name": "knn"}]}).validate_config()
