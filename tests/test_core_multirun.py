"""Hydra multirun with parallel joblib jobs logs every run into one SQLite store."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest


def sweep(store: Path, jobs: int, cwd: Path) -> None:
    values = ",".join(str(i) for i in range(1, jobs + 1))
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    proc = subprocess.run(
        [sys.executable, "-m", "robodiag", "-m", "hydra/launcher=joblib",
         f"hydra.launcher.n_jobs={jobs}", "+stage=compare", f"compare.max_runs={values}",
         f"tracking.path={store / 'mlflow.db'}", f"tracking.artifacts={store / 'art'}",
         "quiet=true"],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]


def finished_parents(store: Path) -> list:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{store / 'mlflow.db'}")
    exp = client.get_experiment_by_name("robodiag")
    runs = client.search_runs([exp.experiment_id], "tags.`robodiag.kind` = 'pipeline'",
                              max_results=1000)
    for run in runs:
        children = client.search_runs(
            [exp.experiment_id], f"tags.mlflow.parentRunId = '{run.info.run_id}'")
        assert [c.info.status for c in children] == ["FINISHED"], run.info.run_id
    return [r for r in runs if r.info.status == "FINISHED"]


def test_three_parallel_jobs_on_a_new_store(tmp_path):
    store = tmp_path / "new-store"
    sweep(store, 3, tmp_path)
    assert len(finished_parents(store)) == 3


@pytest.mark.slow
def test_new_store_race_repeated_then_eight_jobs_on_existing_store(tmp_path):
    """The parallel guarantees: 3 jobs on a new store, five times; then 8 jobs on an
    existing store, three times; no run is lost and every stage run finished."""
    for attempt in range(5):
        store = tmp_path / f"store-{attempt}"
        sweep(store, 3, tmp_path)
        assert len(finished_parents(store)) == 3
    for repeat in range(1, 4):
        sweep(store, 8, tmp_path)
        assert len(finished_parents(store)) == 3 + 8 * repeat
