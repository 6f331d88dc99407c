"""Which skops types robodiag stores and loads: its own list, not skops's default trust."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from robodiag import registry
from robodiag.errors import DataError
from robodiag.models import TRUSTED_SKOPS_TYPES, _refused, log_and_register, skops_io

X = pd.DataFrame(np.random.default_rng(0).normal(size=(30, 2)), columns=["a.mean", "b.fft_38hz"])
Y = np.array(["n", "f", "b"] * 10)


def test_skops_is_imported_without_the_estimator_walk_and_with_its_other_defaults() -> None:
    probe = """
import json, sys
import scipy.special, sklearn.utils, sklearn.utils.discovery
from robodiag.models import skops_io
sio = skops_io()
from skops.io import _trusted_types as t
print(json.dumps({
    "estimators": t.SKLEARN_ESTIMATOR_TYPE_NAMES, "scipy_ufuncs": t.SCIPY_UFUNC_TYPE_NAMES,
    "numpy_ufuncs": len(t.NUMPY_UFUNC_TYPE_NAMES), "numpy_dtypes": len(t.NUMPY_DTYPE_TYPE_NAMES),
    "walk_restored": sklearn.utils.all_estimators is sklearn.utils.discovery.all_estimators,
    "dir_restored": "__dir__" not in vars(scipy.special) and len(dir(scipy.special)) > 100,
    "walked": "sklearn.gaussian_process" in sys.modules, "same": sio is sys.modules["skops.io"],
}))
"""
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          check=True)
    facts = json.loads(done.stdout.splitlines()[-1])
    assert facts["estimators"] == [] and facts["scipy_ufuncs"] == []  # trust only shrank
    assert facts["numpy_ufuncs"] > 50 and facts["numpy_dtypes"] > 10  # numpy defaults kept
    assert facts["walk_restored"] and facts["dir_restored"] and facts["same"]
    assert not facts["walked"]  # no estimator module imported for the trust list


@pytest.mark.parametrize("name", ["svm_ovo", "random_forest", "knn", "logistic"])
def test_every_classifier_round_trips_with_robodiag_s_list_alone(name) -> None:
    fitted = registry.create("classifier", name).pipeline().fit(X, Y)
    data = skops_io().dumps(fitted)
    untrusted, refused = _refused(data)
    assert refused == []
    assert {t for t in untrusted if t.startswith("sklearn.")} <= TRUSTED_SKOPS_TYPES
    back = skops_io().loads(data, trusted=untrusted)
    np.testing.assert_array_equal(back.predict(X), fitted.predict(X))


def _outside_the_list() -> dict[str, object]:
    from sklearn.ensemble import GradientBoostingClassifier
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import MinMaxScaler

    return {
        "minmax": Pipeline([("s", MinMaxScaler()), ("k", KNeighborsClassifier())]).fit(X, Y),
        "boosting": GradientBoostingClassifier(n_estimators=2).fit(X, Y),
    }


def test_scikit_learn_types_outside_the_list_are_refused_whatever_skops_trusts() -> None:
    models = _outside_the_list()
    _, refused = _refused(skops_io().dumps(models["minmax"]))
    assert refused == ["sklearn.preprocessing._data.MinMaxScaler"]
    _, refused = _refused(skops_io().dumps(models["boosting"]))
    # skops trusts its loss internals by default in every case; robodiag does not
    assert "sklearn.ensemble._gb.GradientBoostingClassifier" in refused
    assert "sklearn._loss.loss.HalfMultinomialLoss" in refused
    with pytest.raises(ValueError, match="MinMaxScaler"):  # refused before anything is logged
        log_and_register("sqlite:///nowhere.db", "0", "run", {
            "estimator": models["minmax"], "registered_name": "x", "input_example": X.iloc[:2],
            "pip_requirements": [], "metric": "accuracy", "value": 1.0, "alias": "champion",
            "tags": {}})


@pytest.mark.slow  # ~5 s: logs and registers one model straight through MLflow
def test_a_registered_model_with_an_untrusted_type_is_not_loaded(store_dir) -> None:
    import mlflow
    import mlflow.sklearn
    from mlflow.tracking import MlflowClient

    from robodiag.models import load_registered
    from robodiag.tracking import prepare_store

    uri, exp = prepare_store({"backend": "sqlite", "path": str(store_dir / "mlflow.db"),
                              "artifacts": str(store_dir / "mlartifacts")})
    model = _outside_the_list()["minmax"]
    untrusted, _ = _refused(skops_io().dumps(model))
    client = MlflowClient(tracking_uri=uri)
    run = client.create_run(exp)
    mlflow.set_tracking_uri(uri)
    info = mlflow.sklearn.log_model(model, name="model", run_id=run.info.run_id,
                                    serialization_format="skops",
                                    skops_trusted_types=untrusted, pip_requirements=[])
    client.set_terminated(run.info.run_id)
    client.create_registered_model("ml-test-untrusted")
    client.create_model_version("ml-test-untrusted", info.model_uri, run_id=run.info.run_id)
    with pytest.raises(DataError, match=r"holds untrusted types \['sklearn.preprocessing."
                                        r"_data.MinMaxScaler'\]; refusing to load it"):
        load_registered(uri, "ml-test-untrusted", version=1)


@pytest.mark.slow  # ~3 min: an MLflow server, a small fleet simulated, a model trained on it
def test_train_registers_and_diagnose_loads_through_a_tracking_server(tmp_path) -> None:
    from mlflow_server_support import mlflow_process

    with mlflow_process("server", "--backend-store-uri", f"sqlite:///{tmp_path}/server.db",
                        "--artifacts-destination", str(tmp_path / "served"),
                        cwd=str(tmp_path)) as (_, port):
        base = [sys.executable, "-m", "robodiag", "+robot=delta_drv90l", "+stage=diagnose",
                "fault=friction_j5", "fleet=small", "acquire.diagnostic.current=2",
                "train.model_name=ml-test-server", "tracking=server",
                f"tracking.uri=http://127.0.0.1:{port}", "quiet=true"]
        trained = subprocess.run([*[a for a in base if a != "+stage=diagnose"], "+stage=train",
                                  f"hydra.run.dir={tmp_path / 'train'}"],
                                 capture_output=True, text=True)
        assert trained.returncode == 0, trained.stderr[-2000:]
        for name, extra in [("alias", []), ("version", ["diagnose.model_version=1"])]:
            done = subprocess.run([*base, *extra, f"hydra.run.dir={tmp_path / name}"],
                                  capture_output=True, text=True)
            assert done.returncode == 0, done.stderr[-2000:]
            summary = json.loads((tmp_path / name / "summary.json").read_text())
            assert summary["diagnosis"] == "friction_j5" and summary["model_version"] == 1
