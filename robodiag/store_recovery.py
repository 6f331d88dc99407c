"""A SQLite store left incomplete by a killed creation: set aside and made anew if it holds no
runs, otherwise the user gets the exact remedy."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from robodiag.errors import BadInput


def incomplete_store_runs(db: Path) -> int | None:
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


def recover_sqlite_store(db: Path, uri: str, experiment: str,
                          artifact_location: str | None) -> None:
    """A store left incomplete by a killed creation is set aside and made anew, if it holds no
    runs; otherwise the user gets the exact remedy."""
    runs = incomplete_store_runs(db)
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
        from robodiag.store_template import create_store

        create_store(db, experiment, artifact_location or (db.parent / "mlartifacts").as_uri())
        return
    what = "is not an SQLite database" if runs < 0 else (
        f"has an incomplete or older schema and holds {runs} runs")
    raise BadInput(f"tracking store {db} {what}; back it up, then run 'mlflow db upgrade "
                   f"{uri}', or set tracking.path to a new file")
