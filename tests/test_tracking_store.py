"""New stores from the migrated template, and runs written by robodiag's direct SQL paths as
MLflow's own client reads them."""

from __future__ import annotations

import json
import math
import sqlite3
import threading

import pytest

from robodiag import store_template, tracking
from robodiag.store_sqlite import SqliteRuns


@pytest.fixture(scope="module")
def template_cache():
    """The user's cache, where every command finds the template (built by MLflow once)."""
    return store_template.cache_dir()


@pytest.fixture()
def store(tmp_path, monkeypatch, template_cache):
    monkeypatch.setenv("ROBODIAG_CACHE", str(template_cache))
    cfg = {"backend": "sqlite", "path": str(tmp_path / "store" / "mlflow.db"),
           "artifacts": str(tmp_path / "store" / "art"), "experiment": "plant"}
    uri, exp_id = tracking.prepare_store(cfg)
    return cfg, uri, exp_id


def test_a_new_store_is_the_template_at_mlflows_own_schema(store, tmp_path, template_cache):
    from mlflow.store.db.utils import _get_latest_schema_revision
    from mlflow.tracking import MlflowClient

    cfg, uri, exp_id = store
    db = tracking.sqlite_path(cfg)
    assert store_template.template_path().parent == template_cache
    assert store_template.schema_revision(db) == _get_latest_schema_revision()
    experiment = MlflowClient(tracking_uri=uri).get_experiment_by_name("plant")
    assert experiment.experiment_id == exp_id
    assert experiment.artifact_location == (tmp_path / "store" / "art").as_uri()
    # the runs table's shared view that the printed link opens: the verdict tags as columns
    from robodiag.tracking_links import VIEW_TAG

    columns = json.loads(experiment.tags[VIEW_TAG])["selectedColumns"]
    assert "tags.`verdict`" in columns and "tags.`diagnosis`" in columns
    assert not list(db.parent.glob("*.creating-*"))  # the temporary copy is gone
    # a second store is a copy of the same template, not a new migration
    before = store_template.template_path().stat().st_mtime_ns
    other = {**cfg, "path": str(tmp_path / "other.db")}
    tracking.prepare_store(other)
    assert store_template.template_path().stat().st_mtime_ns == before


def test_the_runs_tables_view_is_a_saved_view_with_the_verdicts_first(store):
    from mlflow.tracking import MlflowClient

    from robodiag.tracking_links import VERDICT_COLUMNS, VIEW_NAME, VIEW_TAG

    cfg, uri, exp_id = store
    client = MlflowClient(tracking_uri=uri)
    record = json.loads(client.get_experiment(exp_id).tags[VIEW_TAG])
    # the MLflow 3 UI's saved-view record (listed under "Views" by name) ...
    assert record["name"] == VIEW_NAME and isinstance(record["createdAt"], int)
    state = json.loads(record["state"])
    first = [f"tags.`{t}`" for t in VERDICT_COLUMNS]
    assert state["selectedColumns"][:len(first)] == first == state["columnOrder"][:len(first)]
    # ... with the layout's own keys beside it, for UIs that read a bare layout
    assert record["selectedColumns"] == state["selectedColumns"]
    # a store an older robodiag made (a bare layout without the order) gets the current view;
    # a current one is left as it is
    db = tracking.sqlite_path(cfg)
    with sqlite3.connect(db) as con:
        con.execute("update experiment_tags set value = ? where key = ?",
                    (json.dumps({"selectedColumns": ["tags.`robot`"]}), VIEW_TAG))
    con.close()
    tracking.prepare_store(cfg)
    renewed = client.get_experiment(exp_id).tags[VIEW_TAG]
    assert json.loads(json.loads(renewed)["state"]) == state
    tracking.prepare_store(cfg)
    assert client.get_experiment(exp_id).tags[VIEW_TAG] == renewed


def test_runs_written_directly_are_mlflows_runs(store):
    from mlflow.tracking import MlflowClient

    cfg, uri, exp_id = store
    runs = SqliteRuns.open(tracking.sqlite_path(cfg), "plant")
    assert runs is not None and runs.experiment_id == exp_id
    run_id = runs.create_run("detect · beagle2", {"robot": "beagle2", "verdict": "FAULT"})
    runs.log_batch(run_id, metrics={"rhi": 0.5, "bad": math.nan}, params={"seed": "7"},
                   tags={"diagnosis": "friction_j5"})
    runs.log_batch(run_id, metrics={"rhi": 0.25})
    runs.set_terminated(run_id, "FINISHED")
    client = MlflowClient(tracking_uri=uri)
    run = client.get_run(run_id)
    assert run.info.run_name == "detect · beagle2"
    assert run.info.status == "FINISHED" and run.info.end_time >= run.info.start_time
    assert run.info.artifact_uri.endswith(f"/{run_id}/artifacts")
    assert run.data.tags["verdict"] == "FAULT" and run.data.tags["diagnosis"] == "friction_j5"
    assert run.data.params == {"seed": "7"}
    assert run.data.metrics["rhi"] == 0.25 and math.isnan(run.data.metrics["bad"])
    assert [m.value for m in client.get_metric_history(run_id, "rhi")] == [0.5, 0.25]
    found = client.search_runs([exp_id], "tags.verdict = 'FAULT'")
    assert [r.info.run_id for r in found] == [run_id]
    # and MLflow's own writes are read back by the direct look-ups
    other = client.create_run(exp_id, run_name="by mlflow",
                              tags={"fingerprint": "abc", tracking.COMPUTED_TAG: "true"})
    client.set_terminated(other.info.run_id, "FINISHED")
    assert runs.find_tagged("fingerprint", "abc", tracking.COMPUTED_TAG) == other.info.run_id
    assert runs.find_tagged("fingerprint", "abd", tracking.COMPUTED_TAG) is None


def test_a_look_up_by_fingerprint_is_one_indexed_query(store):
    cfg, _, _ = store
    runs = SqliteRuns.open(tracking.sqlite_path(cfg), "plant")
    for n in range(3):
        run_id = runs.create_run(f"r{n}", {"fingerprint": f"fp{n}",
                                           tracking.COMPUTED_TAG: "true"})
        runs.set_terminated(run_id, "FINISHED")
    assert runs.find_tagged("fingerprint", "fp1", tracking.COMPUTED_TAG) is not None
    sql = ("select r.run_uuid from tags f join tags c on c.run_uuid = f.run_uuid and "
           "c.key = ? and c.value = 'true' join runs r on r.run_uuid = f.run_uuid "
           "where f.key = 'fingerprint' and f.value = ?")
    plan = " ".join(str(row) for row in runs.con.execute(
        f"explain query plan {sql}", (tracking.COMPUTED_TAG, "fp1")))
    assert store_template.TAG_INDEX in plan, plan


def test_parallel_jobs_on_a_new_store_make_one_store_and_one_experiment(tmp_path, monkeypatch,
                                                                      template_cache):
    monkeypatch.setenv("ROBODIAG_CACHE", str(template_cache))
    cfg = {"backend": "sqlite", "path": str(tmp_path / "mlflow.db"), "experiment": "plant"}
    ids: list[str] = []
    errors: list[BaseException] = []

    def job() -> None:
        try:
            ids.append(tracking.prepare_store(cfg)[1])
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=job) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(set(ids)) == 1 and len(ids) == 4
    with sqlite3.connect(tmp_path / "mlflow.db") as con:
        names = [r[0] for r in con.execute("select name from experiments")]
    assert sorted(names) == ["Default", "plant"]


def test_a_store_of_another_schema_is_left_to_mlflow(store, tmp_path):
    cfg, _, _ = store
    db = tracking.sqlite_path(cfg)
    SqliteRuns.open(db, "plant").create_run("kept", {})
    with sqlite3.connect(db) as con:
        con.execute("update alembic_version set version_num = 'older'")
    assert SqliteRuns.open(db, "plant") is None
    with pytest.raises(tracking.BadInput, match="mlflow db upgrade"):
        tracking.prepare_store(cfg)


def test_without_a_writable_cache_a_store_is_still_made(tmp_path, monkeypatch):
    cache = tmp_path / "cache-file"
    cache.write_text("not a folder")  # the cache cannot be made
    monkeypatch.setenv("ROBODIAG_CACHE", str(cache))
    cfg = {"backend": "sqlite", "path": str(tmp_path / "mlflow.db"), "experiment": "plant"}
    uri, exp_id = tracking.prepare_store(cfg)
    from mlflow.tracking import MlflowClient

    assert MlflowClient(tracking_uri=uri).get_experiment_by_name("plant").experiment_id == exp_id
