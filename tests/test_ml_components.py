"""ml components on small synthetic recordings: features, classifiers, metrics, splits."""

from __future__ import annotations

import numpy as np
import pytest
import robodiag_ml.plugin  # noqa: F401
from robodiag_ml.classifiers import pair_decisions, votes
from robodiag_ml.data import folds, holdout, labelled
from robodiag_ml.features import SignalFeatures
from robodiag_ml.metrics import confusion, macro_f1, pair_matrices

from robodiag import registry
from robodiag.errors import ConfigError, DataError
from robodiag.recording import ChannelSpec, Recording, make_labels

DT, N = 0.005, 400  # 200 Hz sampling, 2 s operations (0.5 Hz bins)


def ops(n: int, cls: str, tone_hz: float, tone: float, seed: int, err: float = 0.0
        ) -> Recording:
    """`n` operations: q_cmd/q_fb of joint 1 (error `err` + noise) and an acc with a tone."""
    rng = np.random.default_rng(seed)
    t = np.arange(N) * DT
    q_cmd = np.broadcast_to(np.sin(np.pi * t), (n, N))
    q_fb = q_cmd - err - rng.normal(0, 1e-3, (n, N))
    acc = tone * np.sin(2 * np.pi * tone_hz * t + rng.uniform(0, 6, (n, 1))) + rng.normal(
        0, 0.05, (n, N))
    specs = (ChannelSpec("q_cmd_1", "q_cmd", 1), ChannelSpec("q_fb_1", "q_fb", 1),
             ChannelSpec("acc_z", "acc", None, axis="z"))
    return Recording(np.stack([q_cmd, q_fb, acc], -1), specs, DT, make_labels(n, cls),
                     meta={"source": "synthetic"}).validate()


def three_classes(n: int = 30, seed: int = 0) -> tuple[Recording, np.ndarray]:
    rec = Recording.concat([ops(n, "normal", 30.0, 1.0, seed),
                            ops(n, "friction", 30.0, 1.0, seed + 1, err=0.01),
                            ops(n, "belt", 42.0, 1.0, seed + 2)])
    return rec, np.asarray(rec.labels["condition"]).astype(str)


def test_statistics_and_fft_lines_are_named_and_exact() -> None:
    rec = ops(4, "normal", 30.0, 2.0, 0, err=0.01)
    fx = SignalFeatures(stats_channels=["q_err_1", "kind:acc"], stats=["mean", "var", "ptp"],
                        fft_channels=["acc_z"], fft_hz=[30.0, 50.0]).fit(rec, None)
    assert fx.feature_names_ == ["q_err_1.mean", "q_err_1.var", "q_err_1.ptp", "acc_z.mean",
                                 "acc_z.var", "acc_z.ptp", "acc_z.fft_30hz", "acc_z.fft_50hz"]
    X = fx.transform(rec)
    err = rec.channel("q_cmd_1") - rec.channel("q_fb_1")  # derived q_err_1 (Eq. 1)
    np.testing.assert_allclose(X[:, 0], err.mean(axis=1))
    np.testing.assert_allclose(X[:, 1], err.var(axis=1))
    # a 2.0 amplitude tone on a bin: the Hann-windowed amplitude spectrum reads 2.0 there
    np.testing.assert_allclose(X[:, 6], 2.0, atol=0.05)
    assert X[:, 7].max() < 0.05


def test_auto_lines_find_the_separating_frequency_on_training_data_only() -> None:
    rec, y = three_classes()
    fx = SignalFeatures(fft_channels=["acc_z"], auto_lines=2, auto_band_hz=[5.0, 90.0],
                        min_separation_hz=2.0).fit(rec, y)
    lines = dict(fx.fitted_state()["lines"])["acc_z"]
    assert sorted(round(f) for f in lines) == [30, 42]
    assert fx.feature_names_ == [f"acc_z.fft_{f:g}hz" for f in lines]
    # restoring the state gives the same features without refitting
    again = SignalFeatures(fft_channels=["acc_z"], auto_lines=2).with_state(fx.fitted_state())
    np.testing.assert_array_equal(again.transform(rec), fx.transform(rec))


def test_frequency_above_nyquist_is_refused_from_config_and_from_data() -> None:
    with pytest.raises(ConfigError, match="90 Hz is above the Nyquist frequency 83.3333 Hz"):
        SignalFeatures(fft_channels=["acc_z"], fft_hz=[90.0], sample_time=0.006).validate_config()
    rec = ops(2, "normal", 30.0, 1.0, 0)
    with pytest.raises(DataError, match="120 Hz is above the Nyquist frequency 100 Hz"):
        SignalFeatures(fft_channels=["acc_z"], fft_hz=[120.0]).fit(rec, None)
    with pytest.raises(DataError, match="channel 'tau_fb_5' is not in the operations"):
        SignalFeatures(stats_channels=["tau_fb_5"], stats=["mean"]).fit(rec, None)


def test_svm_ovo_pair_votes_give_its_prediction() -> None:
    rec, y = three_classes()
    fx = SignalFeatures(stats_channels=["q_err_1"], stats=["mean"], fft_channels=["acc_z"],
                        fft_hz=[30.0, 42.0]).fit(rec, y)
    X = fx.transform(rec)
    model = registry.create("classifier", "svm_ovo", C=10.0).pipeline().fit(X, y)
    pairs = pair_decisions(model, X)
    assert set(pairs) == {("belt", "friction"), ("belt", "normal"), ("friction", "normal")}
    counts = votes(model, X)
    assert counts.sum(axis=1).tolist() == [3] * len(y)  # p(p-1)/2 = 3 votes per operation
    max_wins = np.asarray(model.classes_)[counts.argmax(axis=1)]
    np.testing.assert_array_equal(max_wins, model.predict(X))
    assert (model.predict(X) == y).mean() == 1.0


@pytest.mark.parametrize("name", ["svm_ovo", "random_forest", "knn", "logistic"])
def test_every_classifier_is_a_sklearn_pipeline_that_separates_the_classes(name) -> None:
    from sklearn.pipeline import Pipeline

    rec, y = three_classes()
    X = SignalFeatures(stats_channels=["q_err_1"], stats=["mean"], fft_channels=["acc_z"],
                       fft_hz=[30.0, 42.0]).fit(rec, y).transform(rec)
    model = registry.create("classifier", name).pipeline()
    assert isinstance(model, Pipeline)
    tr, te = holdout(y, 0.25, 0)
    assert (model.fit(X[tr], y[tr]).predict(X[te]) == y[te]).mean() == 1.0
    assert (pair_decisions(model, X) is None) == (name != "svm_ovo")


def test_classifier_parameter_of_the_wrong_type_is_one_line() -> None:
    with pytest.raises(ConfigError, match=r"wrong type for 'C'.*'abc' is not float"):
        registry.create("classifier", "svm_ovo", C="abc")
    with pytest.raises(ConfigError, match="unknown parameter 'depth'"):
        registry.create("classifier", "random_forest", depth=3)


def test_confusion_f1_and_pair_matrices() -> None:
    classes = ["a", "b", "c"]
    y_true = np.array(["a", "a", "b", "b", "c", "c"])
    y_pred = np.array(["a", "b", "b", "b", "c", "a"])
    m = confusion(y_true, y_pred, classes)
    assert m.tolist() == [[1, 1, 0], [0, 2, 0], [1, 0, 1]]
    # F1: a 2/(2+1+1)=0.5, b 4/(4+1)=0.8, c 2/(2+1)=0.667
    assert macro_f1(m) == pytest.approx((0.5 + 0.8 + 2 / 3) / 3)
    pairs = pair_matrices(y_true, y_pred, classes, None)
    assert pairs["a_vs_c"]["matrix"] == [[1, 0], [1, 1]] and pairs["a_vs_c"]["other"] == [1, 0]
    votes_ac = {("a", "b"): y_true, ("a", "c"): np.array(["a", "a", "c", "a", "c", "c"]),
                ("b", "c"): y_true}
    assert pair_matrices(y_true, y_pred, classes, votes_ac)["a_vs_c"]["matrix"] == [[2, 0],
                                                                                     [0, 2]]


def test_splits_are_stratified_seeded_and_classes_checked() -> None:
    rec, y = three_classes(n=40)
    tr, te = holdout(y, 0.25, 3)
    assert [int((y[te] == c).sum()) for c in ("normal", "friction", "belt")] == [10, 10, 10]
    assert np.array_equal(te, holdout(y, 0.25, 3)[1]) and not np.array_equal(
        te, holdout(y, 0.25, 4)[1])
    tested = np.concatenate([t for _, t in folds(y, 4, 0.25, 0)])
    assert sorted(tested.tolist()) == list(range(len(y)))  # every operation tested once
    with pytest.raises(DataError, match="class 'loose' has no operations in operations"):
        labelled(rec, ["normal", "loose"], "operations", 2)
    with pytest.raises(DataError, match="class 'belt' has 40 operation.*needs >= 50"):
        labelled(rec, None, "operations", 50)
    sub, y2 = labelled(rec, ["normal", "belt"], "operations", 2)
    assert sub.n_cycles == 80 and set(y2) == {"normal", "belt"}
