"""New SQLite stores made from a migrated empty template instead of migrating each one.

MLflow creates a store by running its whole chain of schema migrations (seconds). robodiag
does that once per installed MLflow version, into a template kept in the user's cache
(``$ROBODIAG_CACHE``, else ``$XDG_CACHE_HOME/robodiag``, else ``~/.cache/robodiag``), and makes
each new store by copying it under a temporary name, naming its experiment and renaming it into
place. The template holds MLflow's own alembic revision; a store is used by robodiag's direct
SQL paths only while it is at that revision.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
import time
from functools import cache
from importlib import metadata
from pathlib import Path

#: Name of the template's experiment before a copy names it after the configured one.
PLACEHOLDER_EXPERIMENT = "robodiag-template"
#: The index that makes a look-up by fingerprint one indexed query: partial, on the
#: fingerprint tags only, so it costs a few bytes per stage run.
TAG_INDEX = "robodiag_fingerprints"
TAG_INDEX_SQL = (f"CREATE INDEX IF NOT EXISTS {TAG_INDEX} ON tags (value) "
                 "WHERE key = 'fingerprint'")


def cache_dir() -> Path:
    """Where robodiag keeps its store templates."""
    if os.environ.get("ROBODIAG_CACHE"):
        return Path(os.environ["ROBODIAG_CACHE"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "robodiag"


@cache
def _mlflow_version() -> str:
    """The installed MLflow's version (read from its package metadata once per process)."""
    return metadata.version("mlflow")


def template_path() -> Path:
    """The template of the installed MLflow version (it may not exist yet)."""
    return cache_dir() / f"mlflow-{_mlflow_version()}-store.db"


def schema_revision(db: Path) -> str | None:
    """The alembic revision a store's schema is at (None if it has none or is no database)."""
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
            row = con.execute("select version_num from alembic_version").fetchone()
    except sqlite3.Error:
        return None
    return str(row[0]) if row else None


@cache
def _template_revision(path: Path, mtime_ns: int) -> str | None:
    return schema_revision(path)


def template_revision() -> str | None:
    """The revision of the installed MLflow's template, if the template exists."""
    path = template_path()
    try:
        return _template_revision(path, path.stat().st_mtime_ns)
    except OSError:
        return None


def _build(path: Path) -> None:
    """Let MLflow create and migrate an empty store with one experiment at `path`."""
    import logging

    from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore
    from mlflow.tracking import MlflowClient

    for name in ("mlflow", "alembic"):  # its migrations' progress lines are not the user's
        logging.getLogger(name).setLevel(logging.WARNING)
    uri = f"sqlite:///{path}"
    client = MlflowClient(tracking_uri=uri)
    client.create_experiment(PLACEHOLDER_EXPERIMENT, artifact_location="file:///placeholder")
    engine = getattr(SqlAlchemyStore, "_engine_map", {}).pop(uri, None)
    if engine is not None:
        engine.dispose()
    with sqlite3.connect(path) as con:
        con.execute(TAG_INDEX_SQL)


def ensure_template() -> Path:
    """The template of the installed MLflow, built once (under a file lock) if missing or
    not at the revision MLflow itself migrates to."""
    path = template_path()
    if path.is_file() and template_revision() is not None:
        return path
    from filelock import FileLock

    path.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(path) + ".lock", timeout=300):
        if path.is_file() and schema_revision(path) is not None:
            return path
        tmp = path.with_name(f"{path.name}.building-{os.getpid()}")
        tmp.unlink(missing_ok=True)
        try:
            _build(tmp)
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
    return path


def add_shared_view(con: sqlite3.Connection, experiment: str) -> None:
    """Give `experiment` robodiag's view of the runs table (``robodiag.tracking_links``)."""
    from robodiag.tracking_links import VIEW_TAG, shared_view

    con.execute("insert or replace into experiment_tags (key, value, experiment_id) "
                "select ?, ?, experiment_id from experiments where name = ?",
                (VIEW_TAG, shared_view(), experiment))


def _stored_view(con: sqlite3.Connection, experiment: str) -> str | None:
    from robodiag.tracking_links import VIEW_TAG

    row = con.execute("select t.value from experiment_tags t join experiments e on "
                      "e.experiment_id = t.experiment_id where e.name = ? and t.key = ?",
                      (experiment, VIEW_TAG)).fetchone()
    return row[0] if row else None


def shared_view_is_current(db: Path, experiment: str) -> bool:
    """Whether `experiment` in the store at `db` has robodiag's current view of the runs
    table (read only, no lock)."""
    from robodiag.tracking_links import view_is_current

    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=60)
        try:
            return view_is_current(_stored_view(con, experiment))
        finally:
            con.close()
    except sqlite3.Error:
        return False


def refresh_shared_view(db: Path, experiment: str) -> None:
    """Rewrite `experiment`'s view of the runs table in the store at `db` when it is not
    robodiag's current one (a store an older robodiag made); the caller holds the lock."""
    from robodiag.tracking_links import view_is_current

    con = sqlite3.connect(db, timeout=60)
    try:
        if not view_is_current(_stored_view(con, experiment)):
            with con:
                add_shared_view(con, experiment)
    finally:
        con.close()


def create_store(db: Path, experiment: str, artifact_location: str) -> None:
    """Make a new store at `db` from the template, with `experiment` at `artifact_location`.

    The copy is completed under a temporary name and renamed into place: a store at `db` is
    always whole. The caller holds the store's lock.
    """
    try:
        template: Path | None = ensure_template()
    except OSError:  # no writable cache: this store is migrated by MLflow itself
        template = None
    for stale in db.parent.glob(db.name + ".creating-*"):
        stale.unlink(missing_ok=True)  # an earlier creation that was killed (we hold the lock)
    tmp = db.with_name(f"{db.name}.creating-{os.getpid()}")
    try:
        if template is None:
            _build(tmp)
        else:
            shutil.copyfile(template, tmp)
        now = int(time.time() * 1000)
        con = sqlite3.connect(tmp)
        try:
            with con:
                con.execute("update experiments set name = ?, artifact_location = ?, "
                            "creation_time = ?, last_update_time = ? where name = ?",
                            (experiment, artifact_location, now, now, PLACEHOLDER_EXPERIMENT))
                con.execute("update experiments set artifact_location = ?, creation_time = ?, "
                            "last_update_time = ? where experiment_id = 0",
                            (f"{artifact_location.rstrip('/')}/0", now, now))
                add_shared_view(con, experiment)
        finally:
            con.close()
        os.replace(tmp, db)
    finally:
        tmp.unlink(missing_ok=True)
