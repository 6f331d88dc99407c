"""A registered model version loads only if its archive is the one its training run recorded.

Each forged version below names only trusted skops types, so the type allow-list alone would
load it; the digest the training run recorded (`robodiag.model_digest`) refuses it in one line
(exit 2), and no estimator is returned.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from robodiag import model_digest
from robodiag.errors import DataError

NAME = "robodiag-forge-test"


def _train(uri: str, exp: str, client, X: pd.DataFrame) -> str:
    """A training run that registered a fitted model (a new version); its run id."""
    from robodiag import registry
    from robodiag.models import log_and_register

    y = np.array(["n", "f", "b"] * 10)
    fitted = registry.create("classifier", "svm_ovo").pipeline().fit(X, y)
    run = client.create_run(exp, tags={"robodiag.kind": "stage"})
    log_and_register(uri, exp, run.info.run_id, {
        "estimator": fitted, "registered_name": NAME, "input_example": X.iloc[:2],
        "pip_requirements": ["scikit-learn"], "metric": "accuracy", "value": 0.9,
        "alias": "champion", "tags": {}})
    client.set_terminated(run.info.run_id)
    return run.info.run_id


@pytest.fixture(scope="module")
def store(store_dir: Path):
    """(uri, experiment id, client, X, trained run id, folder) with one version trained."""
    from mlflow.tracking import MlflowClient

    from robodiag.tracking import prepare_store

    uri, exp = prepare_store({"backend": "sqlite", "path": str(store_dir / "mlflow.db"),
                              "artifacts": str(store_dir / "mlartifacts")})
    client = MlflowClient(tracking_uri=uri)
    rng = np.random.default_rng(0)
    X = pd.DataFrame(rng.normal(size=(30, 2)), columns=["a.mean", "b.std"])
    return uri, exp, client, X, _train(uri, exp, client, X), store_dir


def _register_by_hand(uri: str, client, run_id: str, estimator) -> str:
    """Log `estimator` as a skops model to run `run_id`, register it, give it the alias."""
    import mlflow
    import mlflow.sklearn

    from robodiag.models import _refused, skops_io

    untrusted, refused = _refused(skops_io().dumps(estimator))
    assert not refused  # only trusted types: the allow-list would let it through
    mlflow.set_tracking_uri(uri)
    info = mlflow.sklearn.log_model(estimator, name="model", run_id=run_id,
                                    serialization_format="skops",
                                    skops_trusted_types=untrusted or None, pip_requirements=[])
    version = client.create_model_version(NAME, info.model_uri, run_id=run_id)
    client.set_registered_model_alias(NAME, "champion", version.version)
    return version.version


def _one_line_exit_2(exc: DataError, capsys) -> str:
    from robodiag import cli

    assert cli.report(exc) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    return err


def test_a_trained_version_carries_its_archive_digest_and_loads(store) -> None:
    from robodiag.models import load_registered

    uri, _, client, X, run_id, _ = store
    version = client.search_model_versions(f"run_id = '{run_id}'")[0].version
    model, info = load_registered(uri, NAME, version=int(version))
    assert info["model_run_id"] == run_id
    recorded = client.get_run(run_id).data.tags[model_digest.DIGEST_TAG]
    assert info["tags"][model_digest.DIGEST_TAG] == recorded and len(recorded) == 64
    assert model.predict(X).shape == (30,)


def test_an_untrained_svc_registered_by_hand_with_the_alias_is_refused(store, capsys) -> None:
    from sklearn.svm import SVC

    from robodiag.models import load_registered

    uri, exp, client, _, _, _ = store
    other = client.create_run(exp).info.run_id  # a run that trained nothing
    version = _register_by_hand(uri, client, other, SVC())
    with pytest.raises(DataError, match=rf"version {version}: its run .* is not a robodiag "
                                        r"training run \(it recorded no model digest\)") as caught:
        load_registered(uri, NAME, alias="champion")
    _one_line_exit_2(caught.value, capsys)


def test_a_forged_archive_under_the_training_run_is_refused(store, capsys) -> None:
    from sklearn.svm import SVC

    from robodiag.models import load_registered

    uri, _, client, _, run_id, _ = store
    # the real training run's id, another archive
    version = _register_by_hand(uri, client, run_id, SVC())
    with pytest.raises(DataError, match=rf"version {version}: its archive \(sha256 .*\) is not "
                                        f"the one its training run {run_id} recorded") as caught:
        load_registered(uri, NAME, alias="champion")
    _one_line_exit_2(caught.value, capsys)


def test_a_replaced_archive_of_a_trained_version_is_refused(store) -> None:
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    from robodiag.models import load_registered, skops_io

    uri, exp, client, X, _, folder = store
    run_id = _train(uri, exp, client, X)
    version = client.search_model_versions(f"run_id = '{run_id}'")[0].version
    recorded = client.get_run(run_id).data.tags[model_digest.DIGEST_TAG]
    stored = next(p for p in (folder / "mlartifacts").rglob("model.skops")
                  if model_digest.archive_digest(p) == recorded)
    stored.write_bytes(skops_io().dumps(make_pipeline(StandardScaler(), SVC())))
    with pytest.raises(DataError, match=rf"version {version}: its archive .* is not the one "
                                        "its training run"):
        load_registered(uri, NAME, version=int(version))


def test_a_version_without_a_training_run_is_refused(store, tmp_path: Path) -> None:
    from robodiag.models import load_registered

    uri, _, client, _, run_id, folder = store
    recorded = client.get_run(run_id).data.tags[model_digest.DIGEST_TAG]
    trained = next(p for p in (folder / "mlartifacts").rglob("model.skops")
                   if model_digest.archive_digest(p) == recorded)
    copy = tmp_path / "copy"
    shutil.copytree(trained.parent, copy)  # the trained archive itself, registered by hand
    version = client.create_model_version(NAME, copy.as_uri(), run_id=None)
    with pytest.raises(DataError, match="has no training run"):
        load_registered(uri, NAME, version=int(version.version))
