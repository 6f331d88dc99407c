"""Trained models in the MLflow model registry: log + register + alias, and load by alias.

A stage hands the runner a model as its ``model`` output (a :class:`ModelSpec` dict); the
runner passes it to the tracker, which calls :func:`log_and_register`. A stage reads a model
back through ``ctx.load_model`` (:func:`load_registered`). Only scikit-learn estimators in the
``skops`` format are supported: never a pickle. What is trusted is decided in code, never
read from the model's own files (:func:`_refused`): scikit-learn's own classes (an estimator
and its fitted internals, restored from their state), and the types that an installed
component declares in its ``fitted_types`` attribute (a component whose fitted model holds
types of another library). ``import mlflow`` and ``import skops.io`` (through
:func:`skops_io`) happen inside the functions.
"""

from __future__ import annotations

import importlib
import inspect
import json
import sys
import tempfile
import zipfile
from collections.abc import Mapping
from io import BytesIO
from pathlib import Path
from typing import Any

from robodiag import model_digest
from robodiag.errors import ConfigError, DataError, RobodiagError

#: skops loaders that restore an object from its state (no function reference, no call): the
#: only nodes through which a scikit-learn class is trusted without a declaration.
STATE_LOADERS = frozenset({"ObjectNode", "TreeNode", "LossNode", "SGDNode", "BunchNode"})
#: The attribute of a component naming the types (``module.Class``) of its fitted model that
#: are not scikit-learn's, e.g. ``("xgboost.sklearn.XGBClassifier", "xgboost.core.Booster")``.
FITTED_TYPES_ATTR = "fitted_types"


class ModelTypesError(RobodiagError):
    """A fitted model holds types that robodiag does not store or load (exit 1: a component
    that does not declare what its model holds)."""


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
    robodiag decides each model's types itself (:func:`_refused`) and passes them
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


def _named_types(node: Any, found: dict[str, set[str]]) -> dict[str, set[str]]:
    """Every type a skops schema names (``__module__.__class__``) with the loaders of its nodes."""
    if isinstance(node, dict):
        module, name = node.get("__module__"), node.get("__class__")
        if isinstance(module, str) and isinstance(name, str):
            found.setdefault(f"{module}.{name}", set()).add(str(node.get("__loader__")))
        for value in node.values():
            _named_types(value, found)
    elif isinstance(node, list):
        for value in node:
            _named_types(value, found)
    return found


def _is_sklearn_class(full: str) -> bool:
    """Whether `full` (``module.Class``) is a class defined in a scikit-learn module."""
    module, _, name = full.rpartition(".")
    if module.split(".")[0] != "sklearn":
        return False
    try:
        obj = getattr(importlib.import_module(module), name, None)
    except Exception:  # noqa: BLE001 - no such scikit-learn module: not trusted
        return False
    return inspect.isclass(obj) and obj.__module__ == module


def declared_types() -> frozenset[str]:
    """The types the installed components declare their fitted models hold (``fitted_types``)."""
    from robodiag import registry

    found: set[str] = set()
    for kind_name in registry.kinds():
        for name in registry.names(kind_name):
            declared = getattr(registry.get(kind_name, name).obj, FITTED_TYPES_ATTR, ())
            found.update(str(t) for t in declared)
    return frozenset(found)


def trusted_types(named: Mapping[str, set[str]], declared: frozenset[str]) -> set[str]:
    """The types of `named` robodiag trusts: scikit-learn classes restored from their state,
    and the `declared` ones."""
    return {t for t, loaders in named.items() if t in declared or (
        loaders <= STATE_LOADERS and _is_sklearn_class(t))}


def _refused(archive: bytes | Path, declared: frozenset[str] | None = None
             ) -> tuple[list[str], list[str]]:
    """(types skops does not trust, the ones robodiag refuses) of a skops archive.

    Refused: a type skops does not trust by default that robodiag does not trust
    (:func:`trusted_types`), and any scikit-learn type named in the archive that is not a
    scikit-learn class restored from its state (a function reference, a reduce call) unless
    declared, whatever skops trusts by default. `declared` defaults to :func:`declared_types`.
    """
    sio = skops_io()
    if isinstance(archive, bytes):
        untrusted = sio.get_untrusted_types(data=archive)
        source: Any = BytesIO(archive)
    else:
        untrusted = sio.get_untrusted_types(file=archive)
        source = archive
    with zipfile.ZipFile(source) as zf:
        named = _named_types(json.loads(zf.read("schema.json")), {})
    declared = declared_types() if declared is None else declared
    trusted = trusted_types(named, declared)
    sklearn_named = {t for t in named if t.split(".")[0] == "sklearn"}
    return sorted(untrusted), sorted((set(untrusted) | sklearn_named) - trusted)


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
        raise ModelTypesError(
            f"the model for '{spec['registered_name']}' holds types robodiag does not store: "
            f"{', '.join(refused)}; the component that builds it must declare them in its "
            f"'{FITTED_TYPES_ATTR}' (docs/plugins.md, \"Trained models\")")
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
    model_digest.record(client, uri, name, version.version, run_id)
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
        model_digest.verify(client, mv, path, where)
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
