"""MLflow tracking behind a small interface; `import mlflow` happens only here, only when used.

One parent run per pipeline execution, one nested run per stage. Results are found again by
the ``fingerprint`` tag of a finished run that computed them (``robodiag.computed = true``).
"""

from __future__ import annotations

import math
import os
import socket
import stat
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

from hydra.experimental.callback import Callback

from robodiag.errors import BadInput, ConfigError

T = TypeVar("T")

COMPUTED_TAG = "robodiag.computed"
#: Tag prefix of a computed run: ``<prefix>.<artifact>`` = the artifact's content digest.
DIGEST_TAG = "robodiag.digest"

#: MLflow's limit on an experiment name.
MAX_EXPERIMENT_NAME = 500
#: Tags naming the process that owns a run: a RUNNING run whose process is gone is reaped.
HOST_TAG = "robodiag.host"
PID_TAG = "robodiag.pid"
PROCESS_START_TAG = "robodiag.process_start"
REAPED_TAG = "robodiag.reaped"
REAPED_BY_TAG = "robodiag.reaped_by"


def process_start(pid: int) -> str:
    """When process `pid` started, as ``<boot id>:<clock ticks since boot>`` (Linux ``/proc``);
    '' where that is not known (then only the PID is compared)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            fields = fh.read().rsplit(b")", 1)[1].split()
        with open("/proc/sys/kernel/random/boot_id") as fh:
            boot = fh.read().strip()
        return f"{boot}:{int(fields[19])}"
    except (OSError, IndexError, ValueError):
        return ""


def process_tags() -> dict[str, str]:
    """The host, PID and start time of this process, as run tags."""
    pid = os.getpid()
    return {HOST_TAG: socket.gethostname(), PID_TAG: str(pid),
            PROCESS_START_TAG: process_start(pid)}


def process_gone(pid_text: str, started: str) -> bool:
    """Whether the process a run's tags name no longer exists on this host: its PID is gone,
    or now belongs to a process with another start time."""
    try:
        pid = int(pid_text)
    except ValueError:
        return False
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass  # another user's process: alive
    now = process_start(pid)
    return bool(started and now and now != started)


class TrackingLost(BadInput):
    """The tracking store or server stopped answering during a run (exit 2, one line)."""


class StoredResult(NamedTuple):
    """A finished run's stored result: where its artifacts are and what it recorded."""

    run_id: str
    path: Path
    tags: dict[str, str]
    metrics: dict[str, float]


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

    def find_result(self, fingerprint: str, destination: Path) -> StoredResult | None:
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
        from robodiag.tracking_server import server_uri

        return server_uri(cfg)  # tracking.uri, or the local tracking file's
    raise ConfigError(f"tracking.backend '{backend}' is unknown; choose sqlite, server or none")


def _incomplete_store_runs(db: Path) -> int | None:
    """Runs held by a store whose schema is incomplete (None if its schema is at MLflow's head).

    Opened read-only with the standard library, so a damaged file is only looked at.
    """
    import sqlite3

    from mlflow.store.db.utils import _get_latest_schema_revision

    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
            tables = {r[0] for r in con.execute("select name from sqlite_master")}
            version = None
            if "alembic_version" in tables:
                row = con.execute("select version_num from alembic_version").fetchone()
                version = row[0] if row else None
            runs = con.execute("select count(*) from runs").fetchone()[0] if (
                "runs" in tables) else 0
    except sqlite3.DatabaseError:
        return -1  # not a database at all
    return None if version == _get_latest_schema_revision() else int(runs)


def _create_sqlite_store(db: Path, experiment: str, artifact_location: str | None) -> None:
    """Create and migrate a new store under a temporary name, then rename it into place.

    A kill during the migration (2-3 s) leaves only the temporary file, never a half-migrated
    store at `db`.
    """
    from mlflow.tracking import MlflowClient

    for stale in db.parent.glob(db.name + ".creating-*"):
        stale.unlink(missing_ok=True)  # an earlier creation that was killed (we hold the lock)
    tmp = db.with_name(f"{db.name}.creating-{os.getpid()}")
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp}")
    if _retry(client.get_experiment_by_name, experiment) is None:
        _retry(client.create_experiment, experiment, artifact_location=artifact_location)
    os.replace(tmp, db)


def _recover_sqlite_store(db: Path, uri: str, experiment: str,
                          artifact_location: str | None) -> None:
    """A store left incomplete by a killed creation is set aside and made anew, if it holds no
    runs; otherwise the user gets the exact remedy."""
    runs = _incomplete_store_runs(db)
    if runs is None:
        return
    if runs == 0:
        from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

        engine = getattr(SqlAlchemyStore, "_engine_map", {}).pop(uri, None)
        if engine is not None:  # its pooled connections still hold the old file
            engine.dispose()
        aside = db.with_name(f"{db.name}.incomplete-{time.strftime('%Y%m%d-%H%M%S')}")
        os.replace(db, aside)
        print(f"robodiag: tracking store {db} had an incomplete schema and no runs (a store "
              f"creation was interrupted); moved it to {aside} and created a new one",
              file=sys.stderr)
        _create_sqlite_store(db, experiment, artifact_location)
        return
    what = "is not an SQLite database" if runs < 0 else (
        f"has an incomplete or older schema and holds {runs} runs")
    raise BadInput(f"tracking store {db} {what}; back it up, then run 'mlflow db upgrade "
                   f"{uri}', or set tracking.path to a new file")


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
    if cfg.get("backend", "sqlite") == "none":
        return
    store_uri(cfg)
    if cfg.get("backend", "sqlite") == "sqlite":
        check_store_file(sqlite_path(cfg))
    experiment = str(cfg.get("experiment") or "robodiag")
    if len(experiment) > MAX_EXPERIMENT_NAME:
        raise ConfigError(f"tracking.experiment is {len(experiment)} characters long; MLflow "
                          f"allows at most {MAX_EXPERIMENT_NAME}")
    hours = cfg.get("stale_after_hours")
    if hours is not None and not (float(hours) > 0 and math.isfinite(float(hours))):
        raise ConfigError(f"tracking.stale_after_hours must be a positive number of hours or "
                          f"null, got {hours}")


def prepare_store(cfg: Mapping[str, Any]) -> tuple[str, str]:
    """Create and migrate the store and the experiment once, under a file lock.

    Returns (tracking URI, experiment id). Safe to call from many processes at once, and
    safe to kill: a new SQLite store appears only once it is complete.
    """
    check_settings(cfg)
    uri, artifact_location = store_uri(cfg)
    from robodiag.tracking_server import check_database

    check_database(uri)  # a PostgreSQL store: its login, in one line without the password
    experiment = str(cfg.get("experiment") or "robodiag")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", "10")
    import logging

    import mlflow.tracking  # noqa: F401 - configures its loggers on import: quiet them after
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

            if sqlite and not db.exists():
                _create_sqlite_store(db, experiment, artifact_location)
            try:
                client = MlflowClient(tracking_uri=uri)
                found = _retry(client.get_experiment_by_name, experiment)
            except Exception:
                if not sqlite:
                    raise
                _recover_sqlite_store(db, uri, experiment, artifact_location)
                client = MlflowClient(tracking_uri=uri)
                found = _retry(client.get_experiment_by_name, experiment)
            if found is None:
                exp_id = _retry(client.create_experiment, experiment,
                                artifact_location=artifact_location)
            else:
                exp_id = found.experiment_id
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

    Every call that fails for another reason than a passing SQLite lock raises `TrackingLost`
    (one line, exit 2); the runner then says where the computed results were kept.
    """

    def __init__(self, cfg: Mapping[str, Any]) -> None:
        self.uri, self.experiment_id = prepare_store(cfg)
        from mlflow.tracking import MlflowClient

        self.client = MlflowClient(tracking_uri=self.uri)
        self.parent_id: str | None = None
        self.stale_after_hours = cfg.get("stale_after_hours")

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
        """Links into the MLflow UI: the runs table of the experiment and the run itself.

        The UI opens experiments in its GenAI view; ``workflowType=machine_learning`` opens
        the runs table. For the embedded store the UI is ``mlflow ui`` on this machine.
        """
        from robodiag.tracking_server import is_database

        if self.uri.startswith("sqlite:///") or is_database(self.uri):
            base = "http://127.0.0.1:5000"
            links = {"ui_command": f"mlflow ui --backend-store-uri {self.uri}"}
        else:
            base = self.uri.rstrip("/")
            links = {}
        links["ui_runs"] = (f"{base}/#/experiments/{self.experiment_id}"
                            "?workflowType=machine_learning")
        if run_id:
            links["ui_run"] = f"{base}/#/experiments/{self.experiment_id}/runs/{run_id}"
        return links

    def reap_stale(self, by: str | None = None) -> int:
        """Mark FAILED the runs left RUNNING by a killed process: at once when that process
        was on this host and is gone (its PID tag names no process, or one with another
        start time); after `stale_after_hours` for runs of other hosts. `by` is the run that
        reaps them (tagged on each)."""
        from mlflow.entities import RunTag

        host = socket.gethostname()
        quoted = host.replace("'", "\\'")
        mine = self._call(self.client.search_runs, [self.experiment_id],
                          f"attributes.status = 'RUNNING' and tags.`{HOST_TAG}` = '{quoted}'",
                          max_results=1000)
        reaped = [(run, f"its process (pid {run.data.tags.get(PID_TAG)} on {host}) no "
                        "longer exists: it was killed") for run in mine
                  if process_gone(run.data.tags.get(PID_TAG, ""),
                                  run.data.tags.get(PROCESS_START_TAG, ""))]
        if self.stale_after_hours is not None:
            cutoff = int((time.time() - float(self.stale_after_hours) * 3600) * 1000)
            query = f"attributes.status = 'RUNNING' and attributes.start_time < {cutoff}"
            old = self._call(self.client.search_runs, [self.experiment_id], query,
                             max_results=1000)
            reaped += [(run, f"still RUNNING after {self.stale_after_hours} h "
                             "(tracking.stale_after_hours): its process was killed")
                       for run in old if run.data.tags.get(HOST_TAG) != host]
        for run, why in reaped:
            tags = [RunTag(REAPED_TAG, why)] + ([RunTag(REAPED_BY_TAG, by)] if by else [])
            self._call(self.client.log_batch, run.info.run_id, tags=tags)
            self._call(self.client.set_terminated, run.info.run_id, status="FAILED")
        return len(reaped)

    def start_parent(self, name: str, tags: Mapping[str, str], params: Mapping[str, str],
                     config_yaml: str) -> str:
        from mlflow.entities import Param

        run = self._call(self.client.create_run, self.experiment_id, run_name=name,
                         tags={**tags, **process_tags()})
        self.parent_id = run.info.run_id
        try:
            self.reap_stale(by=self.parent_id)
            items = [Param(k, str(v)[:6000]) for k, v in params.items()]
            for start in range(0, len(items), 100):
                self._call(self.client.log_batch, self.parent_id,
                           params=items[start : start + 100])
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "config.yaml"
                path.write_text(config_yaml)
                self._call(self.client.log_artifact, self.parent_id, str(path))
        except BaseException:
            end_quietly(self, self.parent_id, "FAILED")
            raise
        return self.parent_id

    def start_stage(self, name: str, tags: Mapping[str, str],
                    params: Mapping[str, str] | None = None) -> str:
        from mlflow.entities import Param

        all_tags = {**tags, **process_tags()}
        if self.parent_id:
            all_tags["mlflow.parentRunId"] = self.parent_id
        run = self._call(self.client.create_run, self.experiment_id, run_name=name,
                         tags=all_tags)
        items = [Param(k, str(v)[:6000]) for k, v in (params or {}).items()]
        for start in range(0, len(items), 100):
            self._call(self.client.log_batch, run.info.run_id, params=items[start : start + 100])
        return run.info.run_id

    def log_stage(self, run_id: str, metrics: Mapping[str, float], directory: Path | None,
                  tags: Mapping[str, str] | None = None) -> None:
        from mlflow.entities import Metric, RunTag

        now = int(time.time() * 1000)
        items = [Metric(k, float(v), now, 0) for k, v in metrics.items()]
        tag_items = [RunTag(k, str(v)) for k, v in (tags or {}).items()]
        for start in range(0, max(len(items), 1), 500):
            self._call(self.client.log_batch, run_id, metrics=items[start : start + 500],
                       tags=tag_items if start == 0 else [])
        if directory is not None and directory.is_dir() and any(directory.iterdir()):
            self._call(self.client.log_artifacts, run_id, str(directory))
            self._link_back(run_id, directory)

    def _local_artifacts(self, run_id: str) -> Path | None:
        """The run's artifact folder when the store keeps artifacts on this machine."""
        from urllib.parse import unquote, urlparse

        uri = self._call(self.client.get_run, run_id).info.artifact_uri
        parsed = urlparse(uri)
        return Path(unquote(parsed.path)) if parsed.scheme in ("file", "") else None

    def _link_back(self, run_id: str, directory: Path) -> None:
        """Replace the run dir's copies of logged files by hard links to the store's: each
        computed artifact is stored once (kept as a copy where links are not possible)."""
        root = self._local_artifacts(run_id)
        if root is None:
            return
        for path in directory.rglob("*"):
            stored = root / path.relative_to(directory)
            if not path.is_file() or not stored.is_file():
                continue
            tmp = path.with_name(f".{path.name}.link")
            try:
                os.link(stored, tmp)
                os.replace(tmp, path)
            except OSError:
                tmp.unlink(missing_ok=True)

    def end(self, run_id: str | None, status: str) -> None:
        if run_id:
            self._call(self.client.set_terminated, run_id, status=status)

    def find_result(self, fingerprint: str, destination: Path) -> StoredResult | None:
        """The stored result of a finished run that computed `fingerprint`, if any.

        Artifacts kept on this machine are read where they lie; a server's are downloaded to
        `destination`.
        """
        query = (
            f"tags.fingerprint = '{fingerprint}' and tags.`{COMPUTED_TAG}` = 'true' "
            "and attributes.status = 'FINISHED'"
        )
        runs = self._call(self.client.search_runs, [self.experiment_id], query,
                          max_results=1, order_by=["attributes.start_time DESC"])
        if not runs:
            return None
        run = runs[0]
        run_id = run.info.run_id
        local = self._local_artifacts(run_id)
        if local is not None:
            path = local / "artifacts"
            if not path.is_dir():
                return None
        else:
            destination.mkdir(parents=True, exist_ok=True)
            try:
                path = Path(_retry(self.client.download_artifacts, run_id, "artifacts",
                                   str(destination)))
            except Exception:  # noqa: BLE001 - artifacts gone: recompute instead of trusting
                return None
        return StoredResult(run_id, path, dict(run.data.tags), dict(run.data.metrics))

    def log_model(self, run_id: str, spec: Mapping[str, Any]) -> dict[str, Any]:
        """Log a stage's ``model`` output to its run, register it, move its alias if better."""
        from robodiag.models import log_and_register

        return log_and_register(self.uri, self.experiment_id, run_id, spec)

    def load_model(self, name: str, alias: str | None = None, version: int | None = None
                   ) -> tuple[Any, dict[str, Any]]:
        """A registered model by alias or version, and its version info (robodiag.models)."""
        from robodiag.models import load_registered

        return load_registered(self.uri, name, alias, version)


def end_quietly(tracker: Any, run_id: str | None, status: str) -> None:
    """End a run on a failure path; a store that is itself failing must not hide the error."""
    try:
        tracker.end(run_id, status)
    except BadInput:
        pass


def make_tracker(cfg: Mapping[str, Any]) -> NullTracker | MlflowTracker:
    """The tracker a `tracking` config node asks for."""
    if cfg.get("backend", "sqlite") == "none":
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
        if tracking.get("backend", "sqlite") != "none":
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
