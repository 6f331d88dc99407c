"""MLflow tracking behind a small interface; `import mlflow` happens only here, only when used.

One parent run per pipeline execution, one nested run per stage. Results are found again by
the ``fingerprint`` tag of a finished run that computed them (``robodiag.computed = true``).
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from hydra.experimental.callback import Callback

from robodiag.errors import BadInput, ConfigError

T = TypeVar("T")

COMPUTED_TAG = "robodiag.computed"


class NullTracker:
    """`tracking=none`: nothing is logged and nothing is reused.

    Models a stage hands over are kept in memory for this run only (so that a model trained
    earlier in the same run can be loaded); the newest version of a name holds every alias.
    """

    uri = None

    def __init__(self) -> None:
        self._models: dict[str, list[Mapping[str, Any]]] = {}

    def start_parent(self, name: str, tags: Mapping[str, str], params: Mapping[str, str],
                     config_yaml: str) -> str | None:
        return None

    def start_stage(self, name: str, tags: Mapping[str, str]) -> str | None:
        return None

    def log_stage(self, run_id: str | None, metrics: Mapping[str, float], directory: Path | None,
                  tags: Mapping[str, str] | None = None) -> None:
        return None

    def end(self, run_id: str | None, status: str) -> None:
        return None

    def find_result(self, fingerprint: str, destination: Path) -> tuple[str, Path] | None:
        return None

    def log_model(self, run_id: str | None, spec: Mapping[str, Any]) -> dict[str, Any]:
        versions = self._models.setdefault(str(spec["registered_name"]), [])
        versions.append(spec)
        return {"model_name": str(spec["registered_name"]), "model_version": len(versions),
                "model_alias": str(spec["alias"]), "alias_moved": True,
                "champion_version": len(versions), "model_registered": False}

    def load_model(self, name: str, alias: str | None = None, version: int | None = None
                   ) -> tuple[Any, dict[str, Any]]:
        versions = self._models.get(name) or []
        number = len(versions) if version is None else int(version)
        if not 1 <= number <= len(versions) or (alias is not None and
                                                  alias != versions[-1]["alias"]):
            wanted = f"alias '{alias}'" if version is None else f"version {version}"
            raise ConfigError(f"tracking=none has no model registry: model '{name}' {wanted} "
                              "was not trained in this run (use tracking=sqlite)")
        spec = versions[number - 1]
        return spec["estimator"], {"model_name": name, "model_version": number,
                                   "model_run_id": None, "aliases": [str(spec["alias"])],
                                   "tags": {k: str(v) for k, v in dict(spec["tags"]).items()}}


def _retry(fn: Callable[..., T], *args: Any, attempts: int = 12, **kwargs: Any) -> T:
    """Call `fn`, retrying while SQLite reports the database as locked or busy."""
    delay = 0.05
    for attempt in range(attempts):
        try:
            return fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - only lock errors are retried
            text = str(exc).lower()
            if attempt == attempts - 1 or not ("locked" in text or "busy" in text):
                raise
            time.sleep(delay)
            delay = min(delay * 2, 2.0)
    raise AssertionError("unreachable")


def sqlite_path(cfg: Mapping[str, Any]) -> Path:
    """Absolute path of the embedded SQLite store."""
    return Path(str(cfg.get("path") or "outputs/mlflow.db")).expanduser().resolve()


def store_uri(cfg: Mapping[str, Any]) -> tuple[str, str | None]:
    """(tracking URI, artifact location or None) for a `tracking` config node."""
    backend = cfg.get("backend", "sqlite")
    if backend == "sqlite":
        db = sqlite_path(cfg)
        artifacts = Path(str(cfg.get("artifacts") or db.parent / "mlartifacts")).resolve()
        return f"sqlite:///{db}", artifacts.as_uri()
    if backend == "server":
        uri = cfg.get("uri")
        if not uri or not str(uri).startswith(("http://", "https://")):
            raise ConfigError(f"tracking=server needs tracking.uri=http(s)://host:port, got "
                              f"{uri!r} (the MLflow file store is not supported)")
        return str(uri), None
    raise ConfigError(f"tracking.backend '{backend}' is unknown; choose sqlite, server or none")


def prepare_store(cfg: Mapping[str, Any]) -> tuple[str, str]:
    """Create and migrate the store and the experiment once, under a file lock.

    Returns (tracking URI, experiment id). Safe to call from many processes at once.
    """
    uri, artifact_location = store_uri(cfg)
    experiment = str(cfg.get("experiment") or "robodiag")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", "10")
    import logging

    from filelock import FileLock, Timeout

    logging.getLogger("urllib3.connectionpool").setLevel(logging.ERROR)
    logging.getLogger("mlflow").setLevel(logging.WARNING)
    logging.getLogger("alembic").setLevel(logging.WARNING)
    sqlite = uri.startswith("sqlite:///")
    try:
        if sqlite:
            db = sqlite_path(cfg)
            db.parent.mkdir(parents=True, exist_ok=True)
            lock = FileLock(str(db) + ".lock", timeout=300)
        else:
            lock = FileLock(str(Path(tempfile.gettempdir()) / "robodiag-tracking.lock"),
                            timeout=300)
        with lock:
            from mlflow.tracking import MlflowClient

            client = MlflowClient(tracking_uri=uri)
            found = _retry(client.get_experiment_by_name, experiment)
            if found is None:
                exp_id = _retry(client.create_experiment, experiment,
                                artifact_location=artifact_location)
            else:
                exp_id = found.experiment_id
    except (OSError, Timeout) as exc:
        raise BadInput(f"cannot open the tracking store {uri} ({exc}); set tracking.path to a "
                       "writable place or use tracking=none") from None
    except Exception as exc:  # noqa: BLE001 - any store failure is the user's store or server
        reason = " ".join(str(exc).split())[:200]
        if sqlite:
            raise BadInput(f"tracking store {uri} is not a usable MLflow database ({reason}); "
                           "point tracking.path at a new file or remove the broken one") from None
        raise BadInput(
            f"tracking server {uri} is unreachable or refused the request "
            f"({type(exc).__name__}: {reason}); start it (mlflow server ...) or use "
            "tracking=sqlite"
        ) from None
    return uri, exp_id


class MlflowTracker:
    """Tracking in an MLflow store (embedded SQLite or a server)."""

    def __init__(self, cfg: Mapping[str, Any]) -> None:
        self.uri, self.experiment_id = prepare_store(cfg)
        from mlflow.tracking import MlflowClient

        self.client = MlflowClient(tracking_uri=self.uri)
        self.parent_id: str | None = None

    def start_parent(self, name: str, tags: Mapping[str, str], params: Mapping[str, str],
                     config_yaml: str) -> str:
        from mlflow.entities import Param

        run = _retry(self.client.create_run, self.experiment_id, run_name=name, tags=dict(tags))
        self.parent_id = run.info.run_id
        items = [Param(k, str(v)[:6000]) for k, v in params.items()]
        for start in range(0, len(items), 100):
            _retry(self.client.log_batch, self.parent_id, params=items[start : start + 100])
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "config.yaml"
            path.write_text(config_yaml)
            _retry(self.client.log_artifact, self.parent_id, str(path))
        return self.parent_id

    def start_stage(self, name: str, tags: Mapping[str, str]) -> str:
        all_tags = dict(tags)
        if self.parent_id:
            all_tags["mlflow.parentRunId"] = self.parent_id
        run = _retry(self.client.create_run, self.experiment_id, run_name=name, tags=all_tags)
        return run.info.run_id

    def log_stage(self, run_id: str, metrics: Mapping[str, float], directory: Path | None,
                  tags: Mapping[str, str] | None = None) -> None:
        from mlflow.entities import Metric, RunTag

        now = int(time.time() * 1000)
        items = [Metric(k, float(v), now, 0) for k, v in metrics.items()]
        tag_items = [RunTag(k, str(v)) for k, v in (tags or {}).items()]
        for start in range(0, max(len(items), 1), 500):
            _retry(self.client.log_batch, run_id, metrics=items[start : start + 500],
                   tags=tag_items if start == 0 else [])
        if directory is not None and directory.is_dir() and any(directory.iterdir()):
            _retry(self.client.log_artifacts, run_id, str(directory))

    def end(self, run_id: str | None, status: str) -> None:
        if run_id:
            _retry(self.client.set_terminated, run_id, status=status)

    def find_result(self, fingerprint: str, destination: Path) -> tuple[str, Path] | None:
        """Download the artifacts of a finished run that computed `fingerprint`, if any."""
        query = (
            f"tags.fingerprint = '{fingerprint}' and tags.`{COMPUTED_TAG}` = 'true' "
            "and attributes.status = 'FINISHED'"
        )
        runs = _retry(self.client.search_runs, [self.experiment_id], query, max_results=1,
                      order_by=["attributes.start_time DESC"])
        if not runs:
            return None
        run_id = runs[0].info.run_id
        destination.mkdir(parents=True, exist_ok=True)
        try:
            local = _retry(self.client.download_artifacts, run_id, "artifacts", str(destination))
        except Exception:  # noqa: BLE001 - artifacts gone: recompute instead of trusting it
            return None
        return run_id, Path(local)

    def log_model(self, run_id: str, spec: Mapping[str, Any]) -> dict[str, Any]:
        """Log a stage's ``model`` output to its run, register it, move its alias if better."""
        from robodiag.models import log_and_register

        return log_and_register(self.uri, self.experiment_id, run_id, spec)

    def load_model(self, name: str, alias: str | None = None, version: int | None = None
                   ) -> tuple[Any, dict[str, Any]]:
        """A registered model by alias or version, and its version info (robodiag.models)."""
        from robodiag.models import load_registered

        return load_registered(self.uri, name, alias, version)


def make_tracker(cfg: Mapping[str, Any]) -> NullTracker | MlflowTracker:
    """The tracker a `tracking` config node asks for."""
    if cfg.get("backend", "sqlite") == "none":
        return NullTracker()
    return MlflowTracker(cfg)


class MultirunStoreSetup(Callback):
    """Hydra callback: create the store and experiment once before parallel jobs start."""

    def on_multirun_start(self, config: Any, **_: Any) -> None:
        tracking = config.get("tracking") or {}
        if tracking.get("backend", "sqlite") != "none":
            prepare_store(tracking)
