"""Runs of an embedded SQLite store read and written with the standard library's sqlite3.

Used only for a store whose schema is at the revision of the installed MLflow's template
(``robodiag.store_template``): the rows are the ones MLflow's own store writes for
``create_run``, ``log_batch`` and ``set_terminated`` (tests/test_tracking_store.py reads them
back through MLflow's client), so MLflow's UI and client see these runs as their own. It spares
a command importing MLflow's SQLAlchemy store (about a second) when it only looks results up
and records runs.
"""

from __future__ import annotations

import math
import sqlite3
import sys
import time
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robodiag.store_template import TAG_INDEX, TAG_INDEX_SQL, template_revision

#: MLflow's limits on a tag value and a param value, and on a key.
MAX_TAG_VALUE = 8000
MAX_PARAM_VALUE = 6000
MAX_KEY = 250
RUN_NAME_TAG = "mlflow.runName"


def _ms() -> int:
    return int(time.time() * 1000)


def _metric_value(value: float) -> tuple[float, int]:
    """(stored value, is_nan) as MLflow stores a metric: NaN as 0 with the flag, ±inf clipped."""
    if math.isnan(value):
        return 0.0, 1
    if math.isinf(value):
        return math.copysign(sys.float_info.max, value), 0
    return value, 0


class SqliteRuns:
    """Look-ups and run records in one SQLite store, for one experiment."""

    def __init__(self, db: Path, experiment_id: str) -> None:
        self.db = db
        self.experiment_id = experiment_id
        self._con: sqlite3.Connection | None = None

    @classmethod
    def open(cls, db: Path, experiment: str) -> SqliteRuns | None:
        """The store at `db` with `experiment` when its schema is the template's and it has
        the tag index; None when MLflow's own store must handle it (other revision, no such
        experiment, not a database)."""
        revision = template_revision()
        if revision is None or not db.is_file():
            return None
        try:
            con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=60)
            try:
                row = con.execute("select version_num from alembic_version").fetchone()
                exp = con.execute("select experiment_id from experiments where name = ? and "
                                  "lifecycle_stage = 'active'", (experiment,)).fetchone()
                index = con.execute("select 1 from sqlite_master where type = 'index' and "
                                    "name = ?", (TAG_INDEX,)).fetchone()
            finally:
                con.close()
        except sqlite3.Error:
            return None
        if not row or row[0] != revision or exp is None or index is None:
            return None
        return cls(db, str(exp[0]))

    @staticmethod
    def add_tag_index(db: Path) -> None:
        """Give an existing store the index on tag values (the caller holds the store lock)."""
        con = sqlite3.connect(db, timeout=60)
        try:
            with con:
                con.execute(TAG_INDEX_SQL)
        finally:
            con.close()

    @property
    def con(self) -> sqlite3.Connection:
        if self._con is None:
            self._con = sqlite3.connect(self.db, timeout=60, isolation_level=None,
                                        check_same_thread=False)
        return self._con

    def _write(self, statements: list[tuple[str, Any]]) -> None:
        """Run `statements` as one transaction (taken at once: no lock upgrade deadlock)."""
        con = self.con
        con.execute("begin immediate")
        try:
            for sql, args in statements:
                if isinstance(args, list):
                    con.executemany(sql, args)
                else:
                    con.execute(sql, args)
            con.execute("commit")
        except BaseException:
            con.execute("rollback")
            raise

    # ------------------------------------------------------------------ writes
    def artifact_root(self) -> str:
        row = self.con.execute("select artifact_location from experiments where "
                               "experiment_id = ?", (int(self.experiment_id),)).fetchone()
        return str(row[0])

    def create_run(self, run_name: str, tags: Mapping[str, str]) -> str:
        """A new RUNNING run with `tags` (and its name as ``mlflow.runName``); its id."""
        run_id = uuid.uuid4().hex
        uri = f"{self.artifact_root().rstrip('/')}/{run_id}/artifacts"
        all_tags = {**tags, RUN_NAME_TAG: run_name}
        self._write([
            ("insert into runs (run_uuid, name, source_type, source_name, entry_point_name, "
             "user_id, status, start_time, end_time, source_version, lifecycle_stage, "
             "artifact_uri, experiment_id, deleted_time) values "
             "(?, ?, 'UNKNOWN', '', '', ?, 'RUNNING', ?, NULL, '', 'active', ?, ?, NULL)",
             (run_id, run_name[:MAX_KEY], str(tags.get("mlflow.user", "unknown")), _ms(), uri,
              int(self.experiment_id))),
            ("insert or replace into tags (key, value, run_uuid) values (?, ?, ?)",
             [(k[:MAX_KEY], str(v)[:MAX_TAG_VALUE], run_id) for k, v in all_tags.items()]),
        ])
        return run_id

    def log_batch(self, run_id: str, metrics: Mapping[str, float] | None = None,
                  params: Mapping[str, str] | None = None,
                  tags: Mapping[str, str] | None = None) -> None:
        """Metrics (step 0, now), params and tags of a run, in one transaction."""
        now = _ms()
        rows = [(k[:MAX_KEY], *_metric_value(float(v)), now, run_id)
                for k, v in (metrics or {}).items()]
        statements: list[tuple[str, Any]] = []
        if params:
            statements.append(("insert or ignore into params (key, value, run_uuid) values "
                               "(?, ?, ?)", [(k[:MAX_KEY], str(v)[:MAX_PARAM_VALUE], run_id)
                                             for k, v in params.items()]))
        if tags:
            statements.append(("insert or replace into tags (key, value, run_uuid) values "
                               "(?, ?, ?)", [(k[:MAX_KEY], str(v)[:MAX_TAG_VALUE], run_id)
                                             for k, v in tags.items()]))
        if rows:
            statements.append(("insert or ignore into metrics (key, value, is_nan, timestamp, "
                               "run_uuid, step) values (?, ?, ?, ?, ?, 0)", rows))
            # the latest value of a metric: MLflow keeps the greatest (step, timestamp, value)
            statements.append((
                "insert into latest_metrics (key, value, is_nan, timestamp, run_uuid, step) "
                "values (?, ?, ?, ?, ?, 0) on conflict (key, run_uuid) do update set "
                "value = excluded.value, is_nan = excluded.is_nan, "
                "timestamp = excluded.timestamp, step = excluded.step where "
                "(excluded.step, excluded.timestamp, excluded.value) > "
                "(latest_metrics.step, latest_metrics.timestamp, latest_metrics.value)", rows))
        if statements:
            self._write(statements)

    def log_dataset(self, run_id: str, dataset: Any) -> None:
        """A dataset input of a run (``robodiag.tracking_datasets.Dataset``), as MLflow's
        ``log_inputs`` records it: one dataset per (name, digest) in the experiment."""
        exp = int(self.experiment_id)
        con = self.con
        con.execute("begin immediate")
        try:
            row = con.execute("select dataset_uuid from datasets where experiment_id = ? and "
                              "name = ? and digest = ?", (exp, dataset.name, dataset.digest)
                              ).fetchone()
            if row is None:
                dataset_uuid = uuid.uuid4().hex
                con.execute("insert into datasets (dataset_uuid, experiment_id, name, digest, "
                            "dataset_source_type, dataset_source, dataset_schema, "
                            "dataset_profile) values (?, ?, ?, ?, ?, ?, ?, ?)",
                            (dataset_uuid, exp, dataset.name, dataset.digest,
                             dataset.source_type, dataset.source, dataset.schema,
                             dataset.profile))
            else:
                dataset_uuid = row[0]
            exists = con.execute("select 1 from inputs where source_type = 'DATASET' and "
                                 "source_id = ? and destination_type = 'RUN' and "
                                 "destination_id = ?", (dataset_uuid, run_id)).fetchone()
            if exists is None:
                input_uuid = uuid.uuid4().hex
                con.execute("insert into inputs (input_uuid, source_type, source_id, "
                            "destination_type, destination_id, step) values "
                            "(?, 'DATASET', ?, 'RUN', ?, 0)", (input_uuid, dataset_uuid, run_id))
                con.execute("insert into input_tags (input_uuid, name, value) values "
                            "(?, 'mlflow.data.context', ?)", (input_uuid, dataset.context))
            con.execute("commit")
        except BaseException:
            con.execute("rollback")
            raise

    def set_terminated(self, run_id: str, status: str) -> None:
        self._write([("update runs set status = ?, end_time = ? where run_uuid = ?",
                      (status, _ms(), run_id))])

    # ----------------------------------------------------------------- look-ups
    def artifact_uri(self, run_id: str) -> str:
        row = self.con.execute("select artifact_uri from runs where run_uuid = ?",
                               (run_id,)).fetchone()
        if row is None:
            raise LookupError(f"run {run_id} is not in {self.db}")
        return str(row[0])

    def run_tags(self, run_id: str) -> dict[str, str]:
        return {k: v for k, v in self.con.execute(
            "select key, value from tags where run_uuid = ?", (run_id,))}

    def run_metrics(self, run_id: str) -> dict[str, float]:
        return {k: (math.nan if nan else float(v)) for k, v, nan in self.con.execute(
            "select key, value, is_nan from latest_metrics where run_uuid = ?", (run_id,))}

    def find_tagged(self, key: str, value: str, computed_tag: str) -> str | None:
        """The newest finished active run of the experiment tagged `key` = `value` that
        computed its result (`computed_tag` = 'true'): for the fingerprint, one query on the
        fingerprint index."""
        if key != "fingerprint":
            raise ValueError(f"look-ups are by fingerprint, not {key}={value!r}")
        row = self.con.execute(
            "select r.run_uuid from tags f "
            "join tags c on c.run_uuid = f.run_uuid and c.key = ? and c.value = 'true' "
            "join runs r on r.run_uuid = f.run_uuid "
            "where f.key = 'fingerprint' and f.value = ? and r.status = 'FINISHED' and "
            "r.lifecycle_stage = 'active' and r.experiment_id = ? "
            "order by r.start_time desc limit 1",
            (computed_tag, value, int(self.experiment_id))).fetchone()
        return None if row is None else str(row[0])

    def running(self, tag: str | None = None, value: str | None = None,
                started_before: int | None = None) -> list[tuple[str, dict[str, str]]]:
        """RUNNING runs of the experiment (tagged `tag` = `value`, or started before a time in
        ms), with their tags."""
        sql = ("select r.run_uuid from runs r where r.status = 'RUNNING' and "
               "r.lifecycle_stage = 'active' and r.experiment_id = ?")
        args: list[Any] = [int(self.experiment_id)]
        if tag is not None:
            sql += " and exists (select 1 from tags t where t.run_uuid = r.run_uuid and " \
                   "t.key = ? and t.value = ?)"
            args += [tag, value]
        if started_before is not None:
            sql += " and r.start_time < ?"
            args.append(started_before)
        ids = [row[0] for row in self.con.execute(sql, args)]
        return [(run_id, self.run_tags(run_id)) for run_id in ids]

    def close(self) -> None:
        if self._con is not None:
            self._con.close()
            self._con = None
