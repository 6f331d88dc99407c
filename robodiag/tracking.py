"""MLflow tracking behind a small interface; `import mlflow` happens only here, only when used.

One parent run per pipeline execution, one nested run per stage. Results are found again by
the ``fingerprint`` tag of a finished run that computed them (``robodiag.computed = true``).
"""

from __future__ import annotations

import contextlib
import math
import os
import socket
import stat
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

from hydra.experimental.callback import Callback

from robodiag.errors import BadInput, ConfigError
from robodiag.tracking_process import (  # noqa: F401 - process_start is of this interface too
    HOST_TAG,
    PID_TAG,
    PROCESS_START_TAG,
    REAPED_BY_TAG,
    REAPED_TAG,
    process_gone,
    process_start,
    process_tags,
)

T = TypeVar("T")

COMPUTED_TAG = "robodiag.computed"
#: Tag prefix of a computed run: ``<prefix>.<artifact>`` = the artifact's content digest.
DIGEST_TAG = "robodiag.digest"

#: MLflow's limit on an experiment name.
MAX_EXPERIMENT_NAME = 500
class TrackingLost(BadInput):
    """The tracking store or server stopped answering during a run (exit 2, one line)."""


class StoredResult(NamedTuple):
    """A finished run's stored result: where its artifacts are and what it recorded."""

    run_id: str
    path: Path
    tags: dict[str, str]
    metrics: dict[str, float]


class RunRecord(NamedTuple):
    """A run as the store holds it: ids, status, start time (ms since the epoch), tags, metrics."""

    run_id: str
    status: str
    start_ms: int
    tags: dict[str, str]
    metrics: dict[str, float]


#: Summary keys (parent-run metrics) that accumulate a unit's work hours.
SESSION_HOURS = "session_hours"
HEALTH_EVALUATED = "health_evaluated"


def accumulated_hours(parents: list[RunRecord]) -> float:
    """Hours a unit worked since its last run whose ``schedule.health_due`` follow-up ran:
    the ``session_hours`` of its finished parent runs after that one (`parents` in any
    order)."""
    hours = 0.0
    for run in sorted(parents, key=lambda r: r.start_ms, reverse=True):
        if run.metrics.get(HEALTH_EVALUATED, 0.0) >= 1.0:
            break
        hours += float(run.metrics.get(SESSION_HOURS, 0.0))
    return hours


class NullTracker:
    """`tracking=none`: nothing is logged and nothing is reused.

    Models a stage hands over are kept in memory for this run only (so that a model trained
    earlier in the same run can be loaded); the newest version of a name holds every alias.
    """

    uri = None

    def __init__(self) -> None:
        self._models: dict[str, list[Mapping[str, Any]]] = {}

    def ui_links(self, run_id: str | None) -> dict[str, str]:
        return {}

    def start_parent(self, name: str, tags: Mapping[str, str], params: Mapping[str, str],
                     config_yaml: str) -> str | None:
        return None

    def start_stage(self, name: str, tags: Mapping[str, str],
                    params: Mapping[str, str] | None = None) -> str | None:
        return None

    def log_stage(self, run_id: str | None, metrics: Mapping[str, float], directory: Path | None,
                  tags: Mapping[str, str] | None = None) -> None:
        return None

    def end(self, run_id: str | None, status: str) -> None:
        return None

    def log_recording(self, run_id: str | None, name: str, digest: str, recording: Any,
                      producer: str | None = None) -> None:
        return None

    def link_artifacts(self, run_id: str | None, source_run: str) -> None:
        return None

    def fingerprint_lock(self, fingerprint: str) -> Any:
        import contextlib

        return contextlib.nullcontext()

    def find_result(self, fingerprint: str, destination: Path) -> StoredResult | None:
        return None

    def search(self, where: str, max_results: int = 5000) -> list[RunRecord]:
        return []

    def run_summary(self, run_id: str) -> dict[str, Any] | None:
        return None

    def unit_hours(self, robot: str, unit: str) -> float:
        return 0.0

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


def backend_of(cfg: Mapping[str, Any]) -> str:
    """``tracking.backend`` of a `tracking` node (absent: the schema's default)."""
    from robodiag.schema import TrackingSchema

    return str(cfg.get("backend", TrackingSchema.backend))


def sqlite_path(cfg: Mapping[str, Any]) -> Path:
    """Absolute path of the embedded SQLite store."""
    from robodiag.schema import TrackingSchema

    return Path(str(cfg.get("path") or TrackingSchema.path)).expanduser().resolve()


def store_uri(cfg: Mapping[str, Any]) -> tuple[str, str | None]:
    """(tracking URI, artifact location or None) for a `tracking` config node."""
    backend = backend_of(cfg)
    if backend == "sqlite":
        db = sqlite_path(cfg)
        artifacts = Path(str(cfg.get("artifacts") or db.parent / "mlartifacts")).resolve()
        return f"sqlite:///{db}", artifacts.as_uri()
    if backend == "server":
        from robodiag.tracking_server import server_uri

        return server_uri(cfg)  # tracking.uri, or the local tracking file's
    raise ConfigError(f"tracking.backend '{backend}' is unknown; choose sqlite, server or none")


def _create_sqlite_store(db: Path, experiment: str, artifact_location: str | None) -> None:
    """Make a new store from the migrated template (``robodiag.store_template``): a copy
    completed under a temporary name, then renamed into place, so a kill never leaves a
    half-made store at `db`."""
    from robodiag.store_template import create_store

    create_store(db, experiment, artifact_location or (db.parent / "mlartifacts").as_uri())


def check_store_file(db: Path) -> None:
    """An existing SQLite store must be a readable, writable, non-empty regular file; a
    missing one is created later. BadInput (one line) otherwise."""
    try:
        info = os.stat(db)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise BadInput(f"tracking store {db} cannot be used ({exc.strerror or exc}); set "
                       "tracking.path to another file") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"tracking.path '{db}' is a folder; give a file in it, e.g. "
                          f"tracking.path={db / 'mlflow.db'}")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"tracking.path '{db}' is not a regular file (a device, FIFO or "
                          "socket); give the path of an SQLite file")
    if info.st_size == 0:
        raise BadInput(f"tracking store {db} is empty (0 bytes): the runs it held are gone; "
                       "restore it from a backup, or delete the file to start a new store")
    if not os.access(db, os.R_OK | os.W_OK):
        raise BadInput(f"tracking store {db} cannot be read and written (permission denied); "
                       "fix its permissions or set tracking.path to another file")


def check_settings(cfg: Mapping[str, Any]) -> None:
    """Judge the `tracking` settings that need no store (before anything runs)."""
    if backend_of(cfg) == "none":
        return
    store_uri(cfg)
    if backend_of(cfg) == "sqlite":
        check_store_file(sqlite_path(cfg))
    experiment = str(cfg.get("experiment") or "robodiag")
    if len(experiment) > MAX_EXPERIMENT_NAME:
        raise ConfigError(f"tracking.experiment is {len(experiment)} characters long; MLflow "
                          f"allows at most {MAX_EXPERIMENT_NAME}")
    hours = cfg.get("stale_after_hours")
    if hours is not None and not (float(hours) > 0 and math.isfinite(float(hours))):
        raise ConfigError(f"tracking.stale_after_hours must be a positive number of hours or "
                          f"null, got {hours}")


def _quiet_mlflow() -> None:
    """Import MLflow's client and quiet the loggers it configures on import."""
    import logging

    import mlflow.tracking  # noqa: F401 - configures its loggers on import: quiet them after

    logging.getLogger("urllib3.connectionpool").setLevel(logging.ERROR)
    logging.getLogger("mlflow").setLevel(logging.WARNING)
    logging.getLogger("alembic").setLevel(logging.WARNING)


def _open_or_create(cfg: Mapping[str, Any], uri: str, experiment: str,
                    artifact_location: str | None) -> str:
    """Under the store's lock: create a missing SQLite store (from the template) or the
    experiment, recover an incomplete store; the experiment id. MLflow is imported only
    when its own store has to answer (a template to build, another schema, a server)."""
    sqlite = uri.startswith("sqlite:///")
    if sqlite:
        from robodiag.store_sqlite import SqliteRuns
        from robodiag.store_template import ensure_template, schema_revision, template_revision

        db = sqlite_path(cfg)
        with contextlib.suppress(OSError):  # no writable cache: MLflow's own store answers
            ensure_template()
        if not db.exists():
            _create_sqlite_store(db, experiment, artifact_location)
        found_runs = SqliteRuns.open(db, experiment)
        if found_runs is not None:
            from robodiag.store_template import refresh_shared_view

            refresh_shared_view(db, experiment)
            return found_runs.experiment_id
    _quiet_mlflow()
    from mlflow.tracking import MlflowClient

    try:
        client = MlflowClient(tracking_uri=uri)
        found = _retry(client.get_experiment_by_name, experiment)
    except Exception:
        if not sqlite:
            raise
        from robodiag.store_recovery import recover_sqlite_store

        recover_sqlite_store(db, uri, experiment, artifact_location)
        client = MlflowClient(tracking_uri=uri)
        found = _retry(client.get_experiment_by_name, experiment)
    if found is None:
        exp_id = _retry(client.create_experiment, experiment,
                        artifact_location=artifact_location)
    else:
        exp_id = found.experiment_id
    if sqlite and schema_revision(db) == template_revision():
        SqliteRuns.add_tag_index(db)  # an older robodiag's store: look-ups by one query
    from robodiag.tracking_links import VIEW_TAG, shared_view, view_is_current

    if found is None or not view_is_current(found.tags.get(VIEW_TAG)):
        _retry(client.set_experiment_tag, exp_id, VIEW_TAG, shared_view())  # verdict columns
    return str(exp_id)


def prepare_store(cfg: Mapping[str, Any]) -> tuple[str, str]:
    """Create the store and the experiment once, under a file lock.

    Returns (tracking URI, experiment id). An existing SQLite store at the installed MLflow's
    schema is only looked at (standard library, no lock); a new one is a copy of a migrated
    template. Safe to call from many processes at once, and safe to kill: a new SQLite store
    appears only once it is complete.
    """
    check_settings(cfg)
    uri, artifact_location = store_uri(cfg)
    from robodiag.tracking_server import check_database

    check_database(uri)  # a PostgreSQL store: its login, in one line without the password
    experiment = str(cfg.get("experiment") or "robodiag")
    sqlite = uri.startswith("sqlite:///")
    if sqlite:
        from robodiag.store_sqlite import SqliteRuns
        from robodiag.store_template import shared_view_is_current

        found = SqliteRuns.open(sqlite_path(cfg), experiment)
        if found is not None and shared_view_is_current(sqlite_path(cfg), experiment):
            return uri, found.experiment_id
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", "10")
    from filelock import FileLock, Timeout

    try:
        if not sqlite:
            _quiet_mlflow()
        if sqlite:
            db = sqlite_path(cfg)
            db.parent.mkdir(parents=True, exist_ok=True)
            lock = FileLock(str(db) + ".lock", timeout=300)
        else:
            lock = FileLock(str(Path(tempfile.gettempdir()) / "robodiag-tracking.lock"),
                            timeout=300)
        with lock:
            exp_id = _open_or_create(cfg, uri, experiment, artifact_location)
    except BadInput:
        raise
    except (OSError, Timeout) as exc:
        raise BadInput(f"cannot open the tracking store {uri} ({exc}); set tracking.path to a "
                       "writable place or use tracking=none") from None
    except Exception as exc:  # noqa: BLE001 - any store failure is the user's store or server
        reason = " ".join(str(exc).split())[:200]
        if sqlite:
            raise BadInput(f"tracking store {uri} cannot be used ({reason}); check the file "
                           "and its folder, or set tracking.path to another file") from None
        raise BadInput(
            f"tracking server {uri} is unreachable or refused the request "
            f"({type(exc).__name__}: {reason}); start it (mlflow server ...) or use "
            "tracking=sqlite"
        ) from None
    return uri, exp_id


class MlflowTracker:
    """Tracking in an MLflow store (embedded SQLite or a server).

    Runs are recorded through ``robodiag.store_sqlite`` for a SQLite store at the installed
    MLflow's schema, else through MLflow's client (``robodiag.tracking_client``); artifacts
    kept on this machine are stored by content (``robodiag.store_content``). Every call that
    fails for another reason than a passing SQLite lock raises `TrackingLost` (one line,
    exit 2); the runner then says where the computed results were kept.
    """

    def __init__(self, cfg: Mapping[str, Any]) -> None:
        from robodiag.tracking_client import make_runs

        self.uri, self.experiment_id = prepare_store(cfg)
        sqlite = self.uri.startswith("sqlite:///")
        self.runs = make_runs(self.uri, self.experiment_id, sqlite_path(cfg) if sqlite else None,
                              str(cfg.get("experiment") or "robodiag"))
        self.parent_id: str | None = None
        self.stale_after_hours = cfg.get("stale_after_hours")
        self.ui_port = int(cfg.get("ui_port") or 5000)
        self._client: Any = None

    @property
    def client(self) -> Any:
        """MLflow's client for this store (imported on first use)."""
        if self._client is None:
            from mlflow.tracking import MlflowClient

            self._client = MlflowClient(tracking_uri=self.uri)
        return self._client

    def _call(self, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        try:
            return _retry(fn, *args, **kwargs)
        except BadInput:
            raise
        except OSError as exc:
            if not exc.filename:
                raise TrackingLost(f"tracking store {self.uri} stopped answering "
                                   f"({type(exc).__name__}: {exc})") from None
            # e.g. an artifact folder that is not writable: name it, not the run dir
            raise BadInput(f"cannot write tracking artifacts to '{exc.filename}' "
                           f"({exc.strerror}); make it writable or set tracking.artifacts=..."
                           ) from None
        except Exception as exc:  # noqa: BLE001 - the store or server failed under us
            if getattr(exc, "error_code", None) == "INVALID_PARAMETER_VALUE":
                raise  # a request robodiag got wrong: a bug, with its traceback
            reason = " ".join(str(exc).split())[:160]
            raise TrackingLost(f"tracking store {self.uri} stopped answering "
                               f"({type(exc).__name__}: {reason})") from None

    def ui_links(self, run_id: str | None) -> dict[str, str]:
        """Links into the MLflow UI (``robodiag.tracking_links``)."""
        from robodiag.tracking_links import ui_links

        return ui_links(self.uri, self.experiment_id, run_id, self.ui_port)

    def reap_stale(self, by: str | None = None) -> int:
        """Mark FAILED the runs left RUNNING by a killed process: at once when that process
        was on this host and is gone (its PID tag names no process, or one with another
        start time); after `stale_after_hours` for runs of other hosts. `by` is the run that
        reaps them (tagged on each)."""
        host = socket.gethostname()
        mine = self._call(self.runs.running, HOST_TAG, host)
        reaped = [(run_id, f"its process (pid {tags.get(PID_TAG)} on {host}) no "
                           "longer exists: it was killed") for run_id, tags in mine
                  if process_gone(tags.get(PID_TAG, ""), tags.get(PROCESS_START_TAG, ""))]
        if self.stale_after_hours is not None:
            cutoff = int((time.time() - float(self.stale_after_hours) * 3600) * 1000)
            old = self._call(self.runs.running, started_before=cutoff)
            reaped += [(run_id, f"still RUNNING after {self.stale_after_hours} h "
                                "(tracking.stale_after_hours): its process was killed")
                       for run_id, tags in old if tags.get(HOST_TAG) != host]
        for run_id, why in reaped:
            tags = {REAPED_TAG: why, **({REAPED_BY_TAG: by} if by else {})}
            self._call(self.runs.log_batch, run_id, tags=tags)
            self._call(self.runs.set_terminated, run_id, "FAILED")
        return len(reaped)

    def start_parent(self, name: str, tags: Mapping[str, str], params: Mapping[str, str],
                     config_yaml: str) -> str:
        self.parent_id = self._call(self.runs.create_run, name, {**tags, **process_tags()})
        try:
            self.reap_stale(by=self.parent_id)
            self._call(self.runs.log_batch, self.parent_id, params=params)
            with tempfile.TemporaryDirectory() as tmp:
                (Path(tmp) / "config.yaml").write_text(config_yaml)
                self._log_files(self.parent_id, Path(tmp))
        except BaseException:
            end_quietly(self, self.parent_id, "FAILED")
            raise
        return self.parent_id

    def start_stage(self, name: str, tags: Mapping[str, str],
                    params: Mapping[str, str] | None = None) -> str:
        all_tags = {**tags, **process_tags()}
        if self.parent_id:
            all_tags["mlflow.parentRunId"] = self.parent_id
        run_id = self._call(self.runs.create_run, name, all_tags)
        if params:
            self._call(self.runs.log_batch, run_id, params=params)
        return run_id

    def log_stage(self, run_id: str, metrics: Mapping[str, float], directory: Path | None,
                  tags: Mapping[str, str] | None = None) -> None:
        if metrics or tags:
            self._call(self.runs.log_batch, run_id, metrics=metrics, tags=tags)
        if directory is not None and directory.is_dir() and any(directory.iterdir()):
            self._log_files(run_id, directory)

    def _log_files(self, run_id: str, directory: Path) -> None:
        """A folder's files as the run's artifacts: by content where the store keeps them on
        this machine (one copy of identical bytes), else through MLflow."""
        local = self._local_artifacts(run_id)
        if local is None:
            self._call(self.runs.log_artifacts, run_id, directory)
            return
        from robodiag.store_content import log_directory

        self._call(log_directory, directory, local, local.parent.parent)

    def _local_artifacts(self, run_id: str) -> Path | None:
        """The run's artifact folder when the store keeps artifacts on this machine."""
        from urllib.parse import unquote, urlparse

        uri = self._call(self.runs.artifact_uri, run_id)
        parsed = urlparse(uri)
        return Path(unquote(parsed.path)) if parsed.scheme in ("file", "") else None

    def end(self, run_id: str | None, status: str) -> None:
        if run_id:
            self._call(self.runs.set_terminated, run_id, status)

    def log_recording(self, run_id: str, name: str, digest: str, recording: Any,
                      producer: str | None = None) -> None:
        """A recording a stage reads, as an MLflow dataset input of its run and of the parent
        (named by the artifact, identified by its content digest)."""
        from robodiag.tracking_datasets import recording_dataset

        dataset = recording_dataset(name, digest, recording, producer)
        for target in dict.fromkeys([run_id, self.parent_id]):
            if target:
                self._call(self.runs.log_dataset, target, dataset)

    def fingerprint_lock(self, fingerprint: str) -> Any:
        """A lock (a file lock beside the SQLite store, or in the temporary folder for a
        server) held while one process computes `fingerprint`, so that parallel jobs compute
        and register it once."""
        from filelock import FileLock

        if self.uri.startswith("sqlite:///"):
            folder = Path(self.uri.removeprefix("sqlite:///")).parent / ".robodiag-locks"
        else:
            folder = Path(tempfile.gettempdir()) / "robodiag-locks"
        folder.mkdir(parents=True, exist_ok=True)
        return FileLock(str(folder / f"{fingerprint}.lock"))

    def link_artifacts(self, run_id: str, source_run: str) -> None:
        """The figures and reports of `source_run` shown by `run_id` too: links to the same
        stored bytes where the store keeps them on this machine (its stage artifacts stay
        with the run that computed them)."""
        source, target = self._local_artifacts(source_run), self._local_artifacts(run_id)
        if source is None or target is None or not source.is_dir():
            return
        from robodiag.store_content import link_files

        self._call(link_files, source, target)

    def find_result(self, fingerprint: str, destination: Path) -> StoredResult | None:
        """The stored result of a finished run that computed `fingerprint`, if any.

        Artifacts kept on this machine are read where they lie; a server's are downloaded to
        `destination`.
        """
        run_id = self._call(self.runs.find_tagged, "fingerprint", fingerprint, COMPUTED_TAG)
        if run_id is None:
            return None
        local = self._local_artifacts(run_id)
        if local is not None:
            path = local / "artifacts"
            if not path.is_dir():
                return None
        else:
            destination.mkdir(parents=True, exist_ok=True)
            try:
                path = _retry(self.runs.download_artifacts, run_id, "artifacts", destination)
            except Exception:  # noqa: BLE001 - artifacts gone: recompute instead of trusting
                return None
        return StoredResult(run_id, path, self._call(self.runs.run_tags, run_id),
                            self._call(self.runs.run_metrics, run_id))

    def search(self, where: str, max_results: int = 5000) -> list[RunRecord]:
        """Runs of the experiment matching the MLflow filter `where`, newest first."""
        runs = self._call(self.client.search_runs, [self.experiment_id], where,
                          max_results=max_results, order_by=["attributes.start_time DESC"])
        return [RunRecord(r.info.run_id, r.info.status, int(r.info.start_time or 0),
                          dict(r.data.tags), dict(r.data.metrics)) for r in runs]

    def run_summary(self, run_id: str) -> dict[str, Any] | None:
        """The stage summary a run computed (its ``summary.json`` artifact), None if absent."""
        import json

        local = self._local_artifacts(run_id)
        try:
            if local is not None:
                text = (local / "artifacts" / "summary.json").read_text()
            else:
                with tempfile.TemporaryDirectory() as tmp:
                    path = _retry(self.client.download_artifacts, run_id,
                                  "artifacts/summary.json", tmp)
                    text = Path(path).read_text()
            data = json.loads(text)
        except Exception:  # noqa: BLE001 - a run without a readable summary has none
            return None
        return data if isinstance(data, dict) else None

    def unit_hours(self, robot: str, unit: str) -> float:
        """Hours unit `unit` of `robot` recorded since its health was last evaluated."""
        quoted = [v.replace("'", "\\'") for v in (robot, unit)]
        where = (f"tags.robot = '{quoted[0]}' and tags.`robot.unit` = '{quoted[1]}' and "
                 "tags.`robodiag.kind` = 'pipeline' and attributes.status = 'FINISHED'")
        return accumulated_hours(self.search(where))

    def log_model(self, run_id: str, spec: Mapping[str, Any]) -> dict[str, Any]:
        """Log a stage's ``model`` output to its run, register it, move its alias if better."""
        from robodiag.models import log_and_register

        _quiet_mlflow()
        return log_and_register(self.uri, self.experiment_id, run_id, spec)

    def load_model(self, name: str, alias: str | None = None, version: int | None = None
                   ) -> tuple[Any, dict[str, Any]]:
        """A registered model by alias or version, and its version info (robodiag.models)."""
        from robodiag.models import load_registered

        _quiet_mlflow()
        return load_registered(self.uri, name, alias, version)


def end_quietly(tracker: Any, run_id: str | None, status: str) -> None:
    """End a run on a failure path; a store that is itself failing must not hide the error."""
    try:
        tracker.end(run_id, status)
    except BadInput:
        pass


def make_tracker(cfg: Mapping[str, Any]) -> NullTracker | MlflowTracker:
    """The tracker a `tracking` config node asks for."""
    if backend_of(cfg) == "none":
        return NullTracker()
    return MlflowTracker(cfg)


class MultirunStoreSetup(Callback):
    """Hydra callback: create the store and experiment once before parallel jobs start, and
    after the sweep collect the jobs' verdicts (``fail_on_fault``: exit 3 once all have run)."""

    #: Job dirs of a finished sweep whose judging stage found a fault (read by the CLI).
    faulty_jobs: list[str] = []
    #: When this sweep started: job summaries older than that belong to an earlier sweep.
    started: float = 0.0

    def on_multirun_start(self, config: Any, **_: Any) -> None:
        MultirunStoreSetup.faulty_jobs = []
        MultirunStoreSetup.started = time.time()
        tracking = config.get("tracking") or {}
        if backend_of(tracking) != "none":
            prepare_store(tracking)

    def on_multirun_end(self, config: Any, **_: Any) -> None:
        import json

        if not config.get("fail_on_fault"):
            return
        sweep_dir = Path(str(config.hydra.sweep.dir))
        for path in sorted(sweep_dir.rglob("summary.json")):
            if not (path.parent / "resolved_config.yaml").is_file():
                continue  # a stage's own summary, not a job's
            if path.stat().st_mtime < MultirunStoreSetup.started:
                continue  # a job of an earlier sweep into the same dir
            try:
                verdict = json.loads(path.read_text()).get("fault_detected")
            except (OSError, ValueError):
                continue
            if verdict:
                MultirunStoreSetup.faulty_jobs.append(str(path.parent))
