"""ml.train / ml.diagnose / ml.evaluate in-process on a small twin config, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from robodiag_ml.stages import check_model_fits

import robodiag
from robodiag.errors import ConfigError
from robodiag.models import dumps_tag

SMALL = ["+robot=delta_drv90l", "acquire.diagnostic.operations=8", "acquire.diagnostic.current=2",
         "train.model_name=ml-test-small", "evaluate.importance_repeats=2", "evaluate.plots=false"]


@pytest.mark.slow  # ~15 s: simulates, logs and registers a model, diagnoses twice
def test_train_registers_diagnose_loads_by_alias_and_train_is_reused(
        tracking_args, run_dir_args, store_dir, tmp_path) -> None:
    from mlflow.tracking import MlflowClient

    trained = robodiag.run([*SMALL, "+stage=train", *tracking_args, *run_dir_args])
    assert trained["model_name"] == "ml-test-small"
    assert trained["stages"]["train"]["reused"] is False
    client = MlflowClient(tracking_uri=f"sqlite:///{store_dir / 'mlflow.db'}")
    champion = client.get_model_version_by_alias("ml-test-small", "champion")
    assert int(champion.version) == trained["champion_version"]
    assert champion.tags["robodiag.robot"] == "delta_drv90l"
    assert json.loads(champion.tags["robodiag.features"])["fft_hz"] == [38.0, 68.0]

    run_dir = tmp_path / "diag"
    diagnosed = robodiag.run([*SMALL, "+stage=diagnose", "fault=friction_j5", *tracking_args,
                              f"hydra.run.dir={run_dir}", "quiet=true"])
    assert diagnosed["stages"]["train"]["reused"] is True  # same fingerprint: not retrained
    assert diagnosed["diagnosis"] == "friction_j5"
    assert diagnosed["model_version"] == int(champion.version)
    assert diagnosed["model_alias"] == "champion"
    assert 0.5 < diagnosed["diagnosis_confidence"] <= 1.0
    on_disk = json.loads((run_dir / "summary.json").read_text())
    assert on_disk["diagnosis"] == "friction_j5" and on_disk["model_version"] == diagnosed[
        "model_version"]

    with pytest.raises(ConfigError, match="model 'ml-test-small' has no alias 'nosuch'") as err:
        robodiag.run([*SMALL, "+stage=diagnose", "diagnose.model_alias=nosuch", *tracking_args,
                      *run_dir_args])
    assert "\n" not in str(err.value) and err.value.exit_code == 2


@pytest.fixture(scope="module")
def registered(store_dir, tmp_path_factory) -> list[str]:
    """Overrides of a small model trained and registered once (version 1 of its name)."""
    from hydra.core.global_hydra import GlobalHydra

    args = [*SMALL, "train.model_name=ml-test-refusals",
            f"tracking.path={store_dir / 'mlflow.db'}",
            f"tracking.artifacts={store_dir / 'mlartifacts'}", "quiet=true"]
    GlobalHydra.instance().clear()
    first = robodiag.run([*args, "+stage=train",
                          f"hydra.run.dir={tmp_path_factory.mktemp('train')}"])
    assert first["model_version"] == 1
    return args


@pytest.mark.slow  # trains once, then a few diagnose runs that retrain for other settings
@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ("diagnose.model_alias=nosuch", "model 'ml-test-refusals' has no alias 'nosuch'; "
         "aliases: champion"),
        ("diagnose.model_version=99", "model 'ml-test-refusals' has no version 99"),
        ("features.fft_hz=[38.0,60.0] diagnose.model_version=1",
         "version 1 was trained on other features"),
        ("robot.name=other_arm diagnose.model_version=1",
         "version 1 was trained for robot 'delta_drv90l', not 'other_arm'"),
    ],
)
def test_registry_refusals_are_one_line_exit_2(registered, tmp_path, overrides, message) -> None:
    with pytest.raises(ConfigError, match=message) as err:
        robodiag.run([*registered, "+stage=diagnose", *overrides.split(),
                      f"hydra.run.dir={tmp_path / 'run'}"])
    assert "\n" not in str(err.value) and err.value.exit_code == 2


def test_evaluate_holdout_with_raw_baseline_in_the_same_split(tracking_args, run_dir_args,
                                                               tmp_path) -> None:
    summary = robodiag.run([*SMALL, "+stage=evaluate", "evaluate.baseline=raw",
                            "evaluate.test_size=0.5", *tracking_args, *run_dir_args])
    assert summary["evaluated_operations"] == 12 and summary["folds"] == 1
    assert 0.0 <= summary["baseline_accuracy"] <= 1.0 and summary["accuracy"] >= 0.8
    files = tmp_path / "run" / "stages" / "evaluate" / "files"
    pairs = json.loads((files / "evaluation.json").read_text())["pairs"]
    assert set(pairs) == {"normal_vs_friction_j5", "normal_vs_belt_looseness_j5",
                          "friction_j5_vs_belt_looseness_j5"}
    assert all(sum(map(sum, p["matrix"])) == 8 for p in pairs.values())  # 4 + 4 test ops
    assert (files / "confusion_baseline.csv").is_file() and (files / "importance.csv").is_file()


def test_without_tracking_diagnose_uses_the_model_trained_in_the_same_run(run_dir_args) -> None:
    summary = robodiag.run([*SMALL, "+stage=diagnose", "fault=none", "tracking=none",
                            *run_dir_args])
    assert summary["diagnosis"] == "normal" and summary["model_version"] == 1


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
        ("evaluate", "features.fft_hz=[38.0,90.0]",
         "90 Hz is above the Nyquist frequency 83.3333 Hz of samples every 6 ms"),
        ("train", "acquire.diagnostic.operations={friction_j5:0}",
         "class 'friction_j5' has no operations"),
        ("train", "classifier.C=abc", "wrong type for 'C' in 'classifier': 'abc' is not float"),
        ("diagnose", "classifier=knn classifier.n_neighbors=2.5",
         "wrong type for 'n_neighbors'"),
        ("evaluate", "evaluate.cv_folds=1", "evaluate.cv_folds must be 0"),
        ("train", "train.test_size=1.5", "train.test_size must be a fraction in \\(0, 1\\)"),
    ],
)
def test_bad_input_is_one_line_exit_2_before_any_stage_runs(
        tracking_args, run_dir_args, tmp_path, stage, override, message) -> None:
    args = [*SMALL, f"+stage={stage}", *override.split(), *run_dir_args, *tracking_args]
    with pytest.raises(ConfigError, match=message) as err:
        robodiag.run(args)
    assert "\n" not in str(err.value) and err.value.exit_code == 2
    assert not (Path(tmp_path) / "run" / "stages").exists()  # nothing was simulated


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
