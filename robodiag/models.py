"""Trained models in the MLflow model registry: log + register + alias, and load by alias.

A stage hands the runner a model as its ``model`` output (a :class:`ModelSpec` dict); the
runner passes it to the tracker, which calls :func:`log_and_register`. A stage reads a model
back through ``ctx.load_model`` (:func:`load_registered`). Only scikit-learn estimators in the
``skops`` format are supported: never a pickle. Loading trusts only the skops types listed in
:data:`TRUSTED_SKOPS_TYPES` (fixed here in code, never read from the model's own files).
``import mlflow`` happens inside the functions.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robodiag.errors import ConfigError, DataError

#: skops types beyond its defaults that scikit-learn's tree, forest and neighbour models need.
TRUSTED_SKOPS_TYPES = frozenset({
    "sklearn.tree._tree.Tree",
    "sklearn.neighbors._kd_tree.KDTree",
    "sklearn.neighbors._ball_tree.BallTree",
    "sklearn.metrics._dist_metrics.EuclideanDistance64",
    "sklearn.metrics._dist_metrics.ManhattanDistance64",
    "sklearn.metrics._dist_metrics.MinkowskiDistance64",
    "sklearn.metrics._dist_metrics.ChebyshevDistance64",
})

METRIC_TAG = "robodiag.validation_metric"
VALUE_TAG = "robodiag.validation_value"

# ModelSpec keys (a plain dict, so stages need no import of this module):
#   estimator        a fitted scikit-learn estimator
#   registered_name  registry name, e.g. robodiag-<robot>
#   input_example    a pandas DataFrame of a few input rows (its columns name the features)
#   pip_requirements list of requirement strings (explicit: no inference)
#   metric, value    the validation metric and its value; the alias moves only when it beats
#                    the current holder (greater is better)
#   alias            alias to move, e.g. champion
#   tags             str -> str tags of the model version (robot, feature names, ...)
SPEC_KEYS = {"estimator", "registered_name", "input_example", "pip_requirements", "metric",
             "value", "alias", "tags"}
#: Keys of the version facts registering returns and of the info loading returns.
VERSION_INFO_KEYS = {"model_name", "model_version", "model_alias", "alias_moved",
                     "champion_version", "model_run_id", "aliases", "model_registered"}


def _untrusted(data: bytes) -> list[str]:
    import skops.io

    return sorted(skops.io.get_untrusted_types(data=data))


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
    import skops.io
    from mlflow.models import infer_signature
    from mlflow.tracking import MlflowClient

    estimator = spec["estimator"]
    untrusted = _untrusted(skops.io.dumps(estimator))
    refused = [t for t in untrusted if t not in TRUSTED_SKOPS_TYPES]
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
    version = client.create_model_version(name, info.model_uri, run_id=run_id, tags=tags)
    alias = str(spec["alias"])
    holder = _alias_holder(client, name, alias)
    best = None
    if holder is not None and holder.tags.get(METRIC_TAG) == metric:
        best = float(holder.tags.get(VALUE_TAG, "nan"))
    moved = holder is None or best is None or not best >= value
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


def load_registered(uri: str, name: str, alias: str | None = None, version: int | None = None
                    ) -> tuple[Any, dict[str, Any]]:
    """The estimator of registered model `name` at `alias` (or `version`) and its version info.

    ConfigError (one line) when the model, alias or version does not exist; DataError when the
    stored model is not a skops scikit-learn model with trusted types only.
    """
    import mlflow
    import skops.io
    import yaml
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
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
        mv = found[0]
    else:
        mv = _alias_holder(client, name, str(alias))
        if mv is None:
            try:
                aliases = sorted(client.get_registered_model(name).aliases or {})
            except Exception:  # noqa: BLE001 - the listing is only a hint
                aliases = []
            raise ConfigError(
                f"model '{name}' has no alias '{alias}'; aliases: {', '.join(aliases) or 'none'}"
                f" (versions 1-{max(int(v.version) for v in versions)}); set "
                "diagnose.model_alias or diagnose.model_version"
            )
    mlflow.set_tracking_uri(uri)
    mlflow.set_registry_uri(uri)  # models:/ URIs resolve through the process-wide registry URI
    where = f"model '{name}' version {mv.version}"
    with tempfile.TemporaryDirectory() as tmp:
        try:
            local = Path(mlflow.artifacts.download_artifacts(
                artifact_uri=f"models:/{name}/{mv.version}", dst_path=tmp))
            flavor = (yaml.safe_load((local / "MLmodel").read_text()).get("flavors") or {}
                      ).get("sklearn") or {}
        except Exception as exc:  # noqa: BLE001 - missing or damaged files in the store
            raise DataError(f"{where} cannot be read from {uri} ({type(exc).__name__}: "
                            f"{' '.join(str(exc).split())[:160]}); train it again") from None
        if flavor.get("serialization_format") != "skops":
            raise DataError(f"{where} is not a skops scikit-learn model; robodiag loads no "
                            "pickles")
        path = local / str(flavor.get("pickled_model", "model.skops"))
        try:
            untrusted = skops.io.get_untrusted_types(file=path)
        except Exception as exc:  # noqa: BLE001 - not a skops archive
            raise DataError(f"{where}: {path.name} is not a readable skops file "
                            f"({type(exc).__name__}); train it again") from None
        refused = [t for t in untrusted if t not in TRUSTED_SKOPS_TYPES]
        if refused:
            raise DataError(f"{where} holds untrusted types {refused}; refusing to load it")
        estimator = skops.io.load(path, trusted=list(untrusted))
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
