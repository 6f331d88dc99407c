"""Which skops types robodiag stores and loads: scikit-learn's own classes without a
declaration, other types only when an installed component declares them, never skops's default
trust of scikit-learn functions."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from robodiag import registry
from robodiag.errors import DataError
from robodiag.models import (
    ModelTypesError,
    _refused,
    declared_types,
    log_and_register,
    skops_io,
)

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
def test_every_classifier_round_trips_with_no_declaration(name) -> None:
    fitted = registry.create("classifier", name).pipeline().fit(X, Y)
    data = skops_io().dumps(fitted)
    untrusted, refused = _refused(data, declared=frozenset())
    assert refused == [] and any(t.startswith("sklearn.") for t in untrusted)
    back = skops_io().loads(data, trusted=untrusted)
    np.testing.assert_array_equal(back.predict(X), fitted.predict(X))


def _scikit_learn_only() -> dict[str, object]:
    from sklearn.ensemble import GradientBoostingClassifier, HistGradientBoostingClassifier
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import MinMaxScaler

    return {
        "minmax": Pipeline([("s", MinMaxScaler()), ("k", KNeighborsClassifier())]).fit(X, Y),
        "boosting": GradientBoostingClassifier(n_estimators=2).fit(X, Y),
        "hist": HistGradientBoostingClassifier(max_iter=3).fit(X, Y),
    }


@pytest.mark.parametrize("name", ["minmax", "boosting", "hist"])
def test_any_scikit_learn_estimator_is_stored_and_loaded_without_declaration(name) -> None:
    model = _scikit_learn_only()[name]
    data = skops_io().dumps(model)
    untrusted, refused = _refused(data, declared=frozenset())
    assert refused == []
    back = skops_io().loads(data, trusted=untrusted)
    np.testing.assert_array_equal(back.predict(X), model.predict(X))


def _third_party() -> object:
    from toy_estimators import NearestCentroidToy

    return NearestCentroidToy().fit(X, Y)


def test_other_types_are_refused_unless_a_component_declares_them() -> None:
    from toy_estimators import FITTED_TYPES

    model = _third_party()
    data = skops_io().dumps(model)
    _, refused = _refused(data, declared=frozenset())
    assert refused == sorted(FITTED_TYPES)
    _, refused = _refused(data, declared=frozenset(FITTED_TYPES[:1]))
    assert refused == ["toy_estimators.Centroids"]  # every type must be declared
    untrusted, refused = _refused(data, declared=frozenset(FITTED_TYPES))
    assert refused == []
    back = skops_io().loads(data, trusted=untrusted)
    np.testing.assert_array_equal(back.predict(X), model.predict(X))
    with pytest.raises(ModelTypesError, match=r"toy_estimators.Centroids.*fitted_types"):
        log_and_register("sqlite:///nowhere.db", "0", "run", {  # refused before any logging
            "estimator": model, "registered_name": "x", "input_example": X.iloc[:2],
            "pip_requirements": [], "metric": "accuracy", "value": 1.0, "alias": "champion",
            "tags": {}})


def test_a_scikit_learn_function_reference_is_refused_whatever_skops_trusts() -> None:
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import FunctionTransformer, normalize

    model = Pipeline([("f", FunctionTransformer(normalize)), ("k", _scikit_learn_only()[
        "minmax"].steps[1][1])]).fit(X, Y)
    _, refused = _refused(skops_io().dumps(model), declared=frozenset())
    assert refused == ["sklearn.preprocessing._data.normalize"]


def test_declared_types_come_from_the_installed_components(monkeypatch) -> None:
    knn = registry.get("classifier", "knn").obj
    assert "toy_estimators.Centroids" not in declared_types()
    monkeypatch.setattr(knn, "fitted_types", ("toy_estimators.Centroids",), raising=False)
    assert "toy_estimators.Centroids" in declared_types()


@pytest.mark.slow  # ~5 s: logs and registers one model straight through MLflow
def test_a_registered_model_with_an_untrusted_type_is_not_loaded(store_dir) -> None:
    import mlflow
    import mlflow.sklearn
    from mlflow.tracking import MlflowClient

    from robodiag.models import load_registered
    from robodiag.tracking import prepare_store

    uri, exp = prepare_store({"backend": "sqlite", "path": str(store_dir / "mlflow.db"),
                              "artifacts": str(store_dir / "mlartifacts")})
    model = _third_party()
    untrusted, _ = _refused(skops_io().dumps(model), declared=frozenset())
    client = MlflowClient(tracking_uri=uri)
    run = client.create_run(exp)
    mlflow.set_tracking_uri(uri)
    info = mlflow.sklearn.log_model(model, name="model", run_id=run.info.run_id,
                                    serialization_format="skops",
                                    skops_trusted_types=untrusted, pip_requirements=[])
    client.set_terminated(run.info.run_id)
    client.create_registered_model("ml-test-untrusted")
    client.create_model_version("ml-test-untrusted", info.model_uri, run_id=run.info.run_id)
    with pytest.raises(DataError, match=r"holds untrusted types \['toy_estimators.Centroids', "
                                        r"'toy_estimators.NearestCentroidToy'\]; refusing"):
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
