"""Trained models in the MLflow model registry: log + register + alias, and load by alias.

A stage hands the runner a model as its ``model`` output (a :class:`ModelSpec` dict); the
runner passes it to the tracker, which calls :func:`log_and_register`. A stage reads a model
back through ``ctx.load_model`` (:func:`load_registered`). Only scikit-learn estimators in the
``skops`` format are supported: never a pickle. Loading trusts only the skops types listed in
:data:`TRUSTED_SKOPS_TYPES` (fixed here in code, never read from the model's own files).
``import mlflow`` and ``import skops.io`` (through :func:`skops_io`) happen inside the functions.
"""

from __future__ import annotations

import json
import sys
import tempfile
import zipfile
from collections.abc import Mapping
from io import BytesIO
from pathlib import Path
from typing import Any

from robodiag.errors import ConfigError, DataError

#: Every scikit-learn type a robodiag model may hold (the estimators the ``classifier`` kinds
#: build and their fitted internals): the only scikit-learn types robodiag stores and loads
#: (:func:`_refused`). numpy and builtin types are left to skops's own defaults.
TRUSTED_SKOPS_TYPES = frozenset({
    "sklearn.pipeline.Pipeline",
    "sklearn.preprocessing._data.StandardScaler",
    "sklearn.svm._classes.SVC",
    "sklearn.ensemble._forest.RandomForestClassifier",
    "sklearn.tree._classes.DecisionTreeClassifier",
    "sklearn.tree._tree.Tree",
    "sklearn.neighbors._classification.KNeighborsClassifier",
    "sklearn.neighbors._kd_tree.KDTree",
    "sklearn.neighbors._ball_tree.BallTree",
    "sklearn.metrics._dist_metrics.EuclideanDistance64",
    "sklearn.metrics._dist_metrics.ManhattanDistance64",
    "sklearn.metrics._dist_metrics.MinkowskiDistance64",
    "sklearn.metrics._dist_metrics.ChebyshevDistance64",
    "sklearn.linear_model._logistic.LogisticRegression",
    "sklearn.calibration.CalibratedClassifierCV",
    "sklearn.calibration._CalibratedClassifier",
    "sklearn.calibration._SigmoidCalibration",
    "sklearn.isotonic.IsotonicRegression",
    "sklearn.model_selection._split._CVIterableWrapper",
})

METRIC_TAG = "robodiag.validation_metric"
VALUE_TAG = "robodiag.validation_value"
CALIBRATION_TAG = "robodiag.calibration_error"

# ModelSpec keys (a plain dict, so stages need no import of this module):
#   estimator        a fitted scikit-learn estimator
#   registered_name  registry name, e.g. robodiag-<robot>
#   input_example    a pandas DataFrame of a few input rows (its columns name the features)
#   pip_requirements list of requirement strings (explicit: no inference)
#   metric, value    the validation metric and its value; the alias moves only when it beats
#                    the current holder (greater is better)
#   alias            alias to move, e.g. champion
#   tags             str -> str tags of the model version (robot, feature names, ...)
#   calibration_error (optional) the expected calibration error: on a tie of `value` the
#                    newer model takes the alias when it is no worse calibrated
SPEC_KEYS = {"estimator", "registered_name", "input_example", "pip_requirements", "metric",
             "value", "alias", "tags"}
#: Keys of the version facts registering returns and of the info loading returns.
VERSION_INFO_KEYS = {"model_name", "model_version", "model_alias", "alias_moved",
                     "champion_version", "model_run_id", "aliases", "model_registered"}


def _no_estimators(*args: Any, **kwargs: Any) -> list[tuple[str, type]]:
    return []


def _no_names() -> list[str]:
    return []


def skops_io() -> Any:
    """``skops.io``, imported without the default trust robodiag never relies on.

    At import, skops builds its default trusted-type lists (``skops.io._trusted_types``): every
    scikit-learn estimator, found by ``sklearn.utils.all_estimators()``, which imports every
    scikit-learn estimator module; and every ``scipy.special`` ufunc, each located by a scan
    of all of ``sys.modules`` (in the CLI, with MLflow and Hydra loaded, over a second).
    robodiag checks each model's types against :data:`TRUSTED_SKOPS_TYPES` and passes them
    explicitly as ``trusted=``, so both lists are emptied while skops is imported (the walk
    answers no estimators, ``scipy.special`` lists no names): trust only shrinks. numpy's,
    builtin and skops's other defaults stay. If other code imported skops.io first, its
    defaults stay whole; :func:`_refused` does not depend on them.
    """
    if "skops.io" not in sys.modules:
        import scipy.special
        import sklearn.utils

        walk = sklearn.utils.all_estimators
        sklearn.utils.all_estimators = _no_estimators
        scipy.special.__dir__ = _no_names
        try:
            import skops.io  # noqa: F401 - imported for sys.modules
        finally:
            sklearn.utils.all_estimators = walk
            del scipy.special.__dir__
    return sys.modules["skops.io"]


def _sklearn_types(node: Any, found: set[str]) -> set[str]:
    """Every ``sklearn`` type or function a skops schema names (``__module__.__class__``)."""
    if isinstance(node, dict):
        module, name = node.get("__module__"), node.get("__class__")
        if isinstance(module, str) and isinstance(name, str) and module.split(".")[0] == "sklearn":
            found.add(f"{module}.{name}")
        for value in node.values():
            _sklearn_types(value, found)
    elif isinstance(node, list):
        for value in node:
            _sklearn_types(value, found)
    return found


def _refused(archive: bytes | Path) -> tuple[list[str], list[str]]:
    """(types skops does not trust, the ones robodiag refuses) of a skops archive.

    Refused: a type skops does not trust that is not in :data:`TRUSTED_SKOPS_TYPES`, and any
    scikit-learn type named in the archive outside that list, whatever skops trusts by default.
    """
    sio = skops_io()
    if isinstance(archive, bytes):
        untrusted = sio.get_untrusted_types(data=archive)
        source: Any = BytesIO(archive)
    else:
        untrusted = sio.get_untrusted_types(file=archive)
        source = archive
    with zipfile.ZipFile(source) as zf:
        named = _sklearn_types(json.loads(zf.read("schema.json")), set())
    return sorted(untrusted), sorted((set(untrusted) | named) - TRUSTED_SKOPS_TYPES)


def log_and_register(uri: str, experiment_id: str, run_id: str, spec: Mapping[str, Any]
                     ) -> dict[str, Any]:
    """Log `spec`'s estimator to run `run_id`, register a version, move the alias if better.

    Returns ``{model_name, model_version, model_alias, alias_moved, champion_version}``.
    """
    missing = SPEC_KEYS - set(spec)
    if missing:
        raise ValueError(f"model output lacks {sorted(missing)}")
    import mlflow
    import mlflow.sklearn
    from mlflow.models import infer_signature
    from mlflow.tracking import MlflowClient

    estimator = spec["estimator"]
    untrusted, refused = _refused(skops_io().dumps(estimator))
    if refused:
        raise ValueError(f"estimator holds types skops does not trust: {refused}")
    example = spec["input_example"]
    mlflow.set_tracking_uri(uri)
    mlflow.set_experiment(experiment_id=experiment_id)
    info = mlflow.sklearn.log_model(
        estimator,
        name="model",
        run_id=run_id,
        signature=infer_signature(example, estimator.predict(example)),
        input_example=example,
        pip_requirements=list(spec["pip_requirements"]),
        serialization_format="skops",
        skops_trusted_types=untrusted or None,
    )
    client = MlflowClient(tracking_uri=uri)
    name, metric, value = str(spec["registered_name"]), str(spec["metric"]), float(spec["value"])
    try:
        client.get_registered_model(name)
    except Exception:  # noqa: BLE001 - absent: create it
        client.create_registered_model(name, description="robodiag trained models")
    tags = {**{k: str(v) for k, v in dict(spec["tags"]).items()}, METRIC_TAG: metric,
            VALUE_TAG: repr(value)}
    if spec.get("calibration_error") is not None:
        tags[CALIBRATION_TAG] = repr(float(spec["calibration_error"]))
    version = client.create_model_version(name, info.model_uri, run_id=run_id, tags=tags,
                                          model_id=info.model_id)  # a server asks for it
    alias = str(spec["alias"])
    holder = _alias_holder(client, name, alias)
    best = None
    if holder is not None and holder.tags.get(METRIC_TAG) == metric:
        best = float(holder.tags.get(VALUE_TAG, "nan"))
    moved = holder is None or best is None or not best >= value
    ece = spec.get("calibration_error")
    if not moved and ece is not None and best == value and holder.tags.get(CALIBRATION_TAG):
        moved = float(ece) <= float(holder.tags[CALIBRATION_TAG])  # a tie: newer, no worse
    if moved:
        client.set_registered_model_alias(name, alias, version.version)
    return {
        "model_name": name,
        "model_version": int(version.version),
        "model_alias": alias,
        "alias_moved": moved,
        "champion_version": int(version.version if moved else holder.version),
    }


def _alias_holder(client: Any, name: str, alias: str) -> Any:
    try:
        return client.get_model_version_by_alias(name, alias)
    except Exception:  # noqa: BLE001 - no such alias
        return None


def _version(client: Any, name: str, version: int) -> Any:
    try:
        return client.get_model_version(name, str(int(version)))
    except Exception:  # noqa: BLE001 - no such version
        return None


def _find_version(client: Any, uri: str, name: str, alias: str | None, version: int | None
                  ) -> Any:
    """The version at `alias` (or `version`): one registry query when it exists; else the
    registry is listed for a one-line ConfigError (DataError when it refuses the query)."""
    mv = (_alias_holder(client, name, str(alias)) if version is None
          else _version(client, name, version))
    if mv is not None:
        return mv
    try:
        versions = client.search_model_versions(f"name = '{name}'")
    except Exception as exc:  # noqa: BLE001
        raise DataError(f"model registry at {uri} refused the query ({exc})") from None
    if not versions:
        raise ConfigError(f"no registered model '{name}' in {uri}; run +stage=train first")
    if version is not None:
        found = [v for v in versions if int(v.version) == int(version)]
        if not found:
            raise ConfigError(
                f"model '{name}' has no version {version}; versions: "
                + ", ".join(str(n) for n in sorted(int(v.version) for v in versions))
            )
        return found[0]
    try:
        aliases = sorted(client.get_registered_model(name).aliases or {})
    except Exception:  # noqa: BLE001 - the listing is only a hint
        aliases = []
    raise ConfigError(
        f"model '{name}' has no alias '{alias}'; aliases: {', '.join(aliases) or 'none'}"
        f" (versions 1-{max(int(v.version) for v in versions)}); set "
        "diagnose.model_alias or diagnose.model_version"
    )


def load_registered(uri: str, name: str, alias: str | None = None, version: int | None = None
                    ) -> tuple[Any, dict[str, Any]]:
    """The estimator of registered model `name` at `alias` (or `version`) and its version info.

    ConfigError (one line) when the model, alias or version does not exist; DataError when the
    stored model is not a skops scikit-learn model with trusted types only. Only the model's
    ``MLmodel`` and its skops file are downloaded; no process-wide MLflow URI is set.
    """
    import mlflow.artifacts
    import yaml
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    mv = _find_version(client, uri, name, alias, version)
    where = f"model '{name}' version {mv.version}"

    def fetch(location: str, file: str, tmp: str) -> Path:
        return Path(mlflow.artifacts.download_artifacts(
            artifact_uri=f"{location.rstrip('/')}/{file}", dst_path=tmp, tracking_uri=uri,
            registry_uri=uri))

    with tempfile.TemporaryDirectory() as tmp:
        try:
            location = client.get_model_version_download_uri(name, mv.version)
            flavor = (yaml.safe_load(fetch(location, "MLmodel", tmp).read_text()).get(
                "flavors") or {}).get("sklearn") or {}
        except Exception as exc:  # noqa: BLE001 - missing or damaged files in the store
            raise DataError(f"{where} cannot be read from {uri} ({type(exc).__name__}: "
                            f"{' '.join(str(exc).split())[:160]}); train it again") from None
        if flavor.get("serialization_format") != "skops":
            raise DataError(f"{where} is not a skops scikit-learn model; robodiag loads no "
                            "pickles")
        file = str(flavor.get("pickled_model", "model.skops"))
        if not file or Path(file).name != file or file in (".", ".."):
            raise DataError(f"{where} names its model file {file!r}, not a file beside MLmodel")
        try:
            path = fetch(location, file, tmp)
            untrusted, refused = _refused(path)
        except Exception as exc:  # noqa: BLE001 - absent or not a skops archive
            raise DataError(f"{where}: {file} is not a readable skops file "
                            f"({type(exc).__name__}); train it again") from None
        if refused:
            raise DataError(f"{where} holds untrusted types {refused}; refusing to load it")
        estimator = skops_io().load(path, trusted=untrusted)
    info = {
        "model_name": name,
        "model_version": int(mv.version),
        "model_run_id": mv.run_id,
        "aliases": list(mv.aliases or []),
        "tags": dict(mv.tags or {}),
    }
    return estimator, info


def dumps_tag(value: Any) -> str:
    """A JSON tag value (sorted keys, compact)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))
