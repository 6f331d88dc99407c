"""ml.train / ml.evaluate in-process on one-unit twin data and any labelled recording, and bad
input (the fleet stages: tests/test_ml_fleet.py)."""

from __future__ import annotations

import pytest
from robodiag_ml.stages import check_model_fits

from robodiag.errors import ConfigError
from robodiag.models import dumps_tag

#: paper 001's one-unit diagnosis data of the twin (stage sim.acquire_diagnostic, 8 per class)
SMALL = ["+robot=delta_drv90l", "acquire.diagnostic.operations=8", "acquire.diagnostic.current=2",
         "train.model_name=ml-test-small", "evaluate.importance_repeats=2", "evaluate.plots=false"]


def test_evaluate_holdout_with_raw_baseline_in_the_same_split(tmp_path) -> None:
    """Paper 001's one-unit classes (joint 5 of one robot, 75/25 holdout) on ml.evaluate."""
    from robodiag.testing import compose, run_stage

    cfg = compose([*SMALL, "features=drv90l_joint5", "classifier=svm_ovo",
                   "evaluate.baseline=raw", "evaluate.test_size=0.5"])
    ops = run_stage("sim.acquire_diagnostic", {}, cfg, tmp_path / "ops")["operations"]
    out = run_stage("ml.evaluate", {"operations": ops}, cfg, tmp_path / "eval")
    summary = out["summary"]
    assert summary["evaluated_operations"] == 12 and summary["folds"] == 1
    assert 0.0 <= summary["baseline_accuracy"] <= 1.0 and summary["accuracy"] >= 0.8
    pairs = out["files"]["evaluation.json"]["pairs"]
    assert set(pairs) == {"normal_vs_friction_j5", "normal_vs_belt_looseness_j5",
                          "friction_j5_vs_belt_looseness_j5"}
    assert all(sum(map(sum, p["matrix"])) == 8 for p in pairs.values())  # 4 + 4 test ops
    assert "confusion_baseline.csv" in out["files"] and "importance.csv" in out["files"]


def test_model_for_another_robot_or_other_features_is_refused() -> None:
    features = {"name": "signal_features", "fft_hz": [38.0]}
    info = {"model_name": "m", "model_version": 3,
            "tags": {"robodiag.robot": "beagle2", "robodiag.features": dumps_tag(features)}}
    with pytest.raises(ConfigError, match="version 3 was trained for robot 'beagle2', not 'x'"):
        check_model_fits(info, "x", features)
    with pytest.raises(ConfigError, match="trained on other features"):
        check_model_fits(info, "beagle2", {**features, "fft_hz": [40.0]})
    check_model_fits(info, "beagle2", features)


@pytest.mark.parametrize(
    ("stage", "override", "message"),
    [
        ("ml.evaluate", "features.fft_hz=[38.0,90.0]",
         "90 Hz is above the Nyquist frequency 83.3333 Hz of samples every 6 ms"),
        ("sim.acquire_diagnostic", "acquire.diagnostic.operations={friction_j5:0}",
         "class 'friction_j5' has no operations"),
        ("ml.evaluate", "evaluate.cv_folds=1", "evaluate.cv_folds must be 0"),
        ("ml.train", "train.test_size=1.5", "train.test_size must be a fraction in \\(0, 1\\)"),
    ],
)
def test_bad_input_is_one_line_before_the_stage_runs(stage, override, message) -> None:
    from robodiag.registry import get_stage
    from robodiag.testing import compose, stage_config

    cfg = compose([*SMALL, "features=drv90l_joint5", *override.split()])
    with pytest.raises(ConfigError, match=message) as err:
        sd = get_stage(stage)
        sub = stage_config(stage, cfg)
        sd.check(sub)
        if "features" in sd.config:  # the components' own checks (the runner's validation)
            from robodiag.registry import create_from_config

            create_from_config("features", sub.features, "'features'").validate_config()
    assert "\n" not in str(err.value) and err.value.exit_code == 2


def test_evaluate_runs_on_any_labelled_recording_with_kfold_and_raw_baseline(tmp_path) -> None:
    """A UCI-like set: 15 samples x 6 force channels, 4 classes, no twin channels at all."""
    import numpy as np
    from omegaconf import OmegaConf

    from robodiag.context import StageContext
    from robodiag.recording import ChannelSpec, Recording, make_labels
    from robodiag.registry import get_stage

    rng = np.random.default_rng(1)
    classes = np.repeat(["normal", "collision", "obstruction", "front_col"], [20, 12, 9, 6])
    data = rng.normal(size=(len(classes), 15, 6))
    for k, name in enumerate(["collision", "obstruction", "front_col"]):  # fx, fy, fz
        data[classes == name, :, k] += 3.0
    specs = tuple(ChannelSpec(n, "force", None, "N") for n in ("fx", "fy", "fz", "tx", "ty", "tz"))
    labels = make_labels(len(classes))
    labels["condition"] = classes
    rec = Recording(data, specs, 0.021, labels, meta={"source": "uci-like"}).validate()
    cfg = OmegaConf.create({
        "features": {"name": "signal_features", "stats_channels": ["kind:force"],
                     "stats": ["mean", "var", "min", "max"]},
        "classifier": {"name": "logistic"},
        "evaluate": {"cv_folds": 3, "baseline": "raw", "importance_repeats": 1,
                     "plots": False},
    })
    out = get_stage("ml.evaluate").fn({"operations": rec}, cfg,
                                      StageContext("evaluate", "ml.evaluate", tmp_path, True))
    assert out["summary"]["evaluated_operations"] == 47 and out["summary"]["folds"] == 3
    assert out["metrics"]["accuracy"] > 0.9  # fx, fy, fz carry the classes
    assert "baseline (raw 90 values of kind:force" in out["text"]  # the 90 raw values
    assert out["ml_evaluation"]["classes"] == ["normal", "collision", "obstruction", "front_col"]
    pairs = out["ml_evaluation"]["pairs"]
    assert len(pairs) == 6 and pairs["normal_vs_collision"]["source"] == "final prediction"
    top = out["ml_evaluation"]["importance_names"][int(np.argmax(
        out["ml_evaluation"]["importance_mean"]))]
    assert top.split(".")[0] in ("fx", "fy", "fz")


@pytest.mark.slow  # ~10 s: four models logged and registered
def test_alias_moves_only_to_a_better_model_and_loads_back_trusted_types_only(store_dir) -> None:
    import numpy as np
    import pandas as pd

    from robodiag import registry
    from robodiag.models import load_registered, log_and_register
    from robodiag.tracking import prepare_store

    uri, exp = prepare_store({"backend": "sqlite", "path": str(store_dir / "mlflow.db"),
                              "artifacts": str(store_dir / "mlartifacts")})
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    rng = np.random.default_rng(0)
    X = pd.DataFrame(rng.normal(size=(30, 2)), columns=["a.mean", "b.fft_38hz"])
    y = np.array(["n", "f", "b"] * 10)
    moved = []
    for value, name in [(0.8, "knn"), (0.7, "random_forest"), (0.8, "svm_ovo"),
                        (0.9, "knn")]:
        fitted = registry.create("classifier", name).pipeline().fit(X, y)
        run = client.create_run(exp)
        info = log_and_register(uri, exp, run.info.run_id, {
            "estimator": fitted, "registered_name": "ml-test-alias", "input_example": X.iloc[:2],
            "pip_requirements": ["scikit-learn"], "metric": "accuracy", "value": value,
            "alias": "champion", "tags": {"robodiag.classifier": name}})
        client.set_terminated(run.info.run_id)
        moved.append((info["model_version"], info["alias_moved"], info["champion_version"]))
    assert moved == [(1, True, 1), (2, False, 1), (3, False, 1), (4, True, 4)]  # ties stay
    model, info = load_registered(uri, "ml-test-alias", alias="champion")
    assert info["model_version"] == 4 and info["tags"]["robodiag.classifier"] == "knn"
    np.testing.assert_array_equal(model.predict(X), fitted.predict(X))  # the same knn back
    forest, _ = load_registered(uri, "ml-test-alias", version=2)  # tree internals: allow-listed
    assert type(forest[-1]).__name__ == "RandomForestClassifier"
    with pytest.raises(ConfigError, match="model 'ml-test-alias' has no version 9"):
        load_registered(uri, "ml-test-alias", version=9)
