"""Scale-out benchmarks: a 24-unit detect sweep on a local Ray cluster with 1 and 2 workers,
and 16 concurrent writers into an MLflow server on PostgreSQL. Each measures its reference
in the same run, asserts no lost run and a ratio, and prints the absolutes with the load.

    python -m pytest tests/bench_scaleout.py -m benchmark -s -q -p no:cacheprovider
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.benchmark

UNITS = 24
WRITERS = 16
RUNS_PER_WRITER = 8


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load {one:.1f}/{five:.1f} on {os.cpu_count()} cores"


def parents(store: Path) -> list:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{store / 'mlflow.db'}")
    exp = client.get_experiment_by_name("robodiag")
    return client.search_runs([exp.experiment_id], "tags.`robodiag.kind` = 'pipeline'",
                              max_results=1000)


def test_ray_sweep_of_24_units_on_1_and_2_workers(tmp_path):
    """Every unit (its own ``acquire.seed`` draw) judged on a local Ray cluster, once with one
    worker and once with two: 24 finished jobs and 24 finished runs each time; the jobs' span
    (first run start to last run end, from the store) shrinks with the second worker."""
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    from test_scaleout_ray import finished_jobs, ray_sweep

    seeds = list(range(100, 100 + UNITS))
    figures = {}
    for workers in (1, 2):
        store = tmp_path / f"store-{workers}"
        sweep_dir = tmp_path / f"sweep-{workers}"
        start = time.perf_counter()
        proc = ray_sweep(seeds, workers, sweep_dir,
                         [f"tracking.path={store / 'mlflow.db'}",
                          f"tracking.artifacts={store / 'art'}"], tmp_path, ["+robot=beagle2"])
        wall = time.perf_counter() - start
        assert proc.returncode == 0, proc.stderr[-3000:]
        jobs = finished_jobs(sweep_dir)
        runs = parents(store)
        lost = UNITS - sum(j["status"] == "finished" for j in jobs.values())
        unfinished = UNITS - sum(r.info.status == "FINISHED" for r in runs)
        assert lost == 0 and unfinished == 0, (lost, unfinished)
        span = (max(r.info.end_time for r in runs) - min(r.info.start_time for r in runs)) / 1e3
        figures[workers] = (wall, span)
        print(f"\nray sweep, {UNITS} units, {workers} worker(s): command {wall:.1f} s, jobs "
              f"{span:.1f} s ({span / UNITS:.2f} s per unit), 0 lost runs; {load()}")
    speedup = figures[1][1] / figures[2][1]
    print(f"ray sweep speed-up with 2 workers: jobs {speedup:.2f}x, command "
          f"{figures[1][0] / figures[2][0]:.2f}x; {load()}")
    assert speedup > 1.2, figures


def _writer(url: str, experiment_id: str, runs: int, done: list, errors: list) -> None:
    """What a robodiag job writes per run: tags, params, metrics, an artifact, the end."""
    from mlflow.entities import Metric, Param, RunTag
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=url)
    try:
        for i in range(runs):
            run = client.create_run(experiment_id, tags={"robodiag.kind": "pipeline",
                                                         "robot": "delta_drv90l"})
            rid = run.info.run_id
            now = int(time.time() * 1000)
            client.log_batch(rid, metrics=[Metric(f"m{k}", float(k * i), now, 0)
                                           for k in range(5)],
                             params=[Param(f"p{k}", str(k)) for k in range(10)],
                             tags=[RunTag("verdict", "OK"), RunTag("joint", "J5")])
            client.log_text(rid, f"unit {i}\n", "report.txt")
            client.set_terminated(rid, "FINISHED")
            done.append(rid)
    except Exception as exc:  # noqa: BLE001 - counted and reported as lost runs
        errors.append(f"{type(exc).__name__}: {str(exc)[:200]}")


def write_concurrently(url: str, experiment_id: str, writers: int, runs: int
                       ) -> tuple[float, list, list]:
    done: list = []
    errors: list = []
    threads = [threading.Thread(target=_writer, args=(url, experiment_id, runs, done, errors))
               for _ in range(writers)]
    start = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return time.perf_counter() - start, done, errors


def test_16_concurrent_writers_into_an_mlflow_server_on_postgres(tmp_path):
    """16 writers at once into ``mlflow server`` on PostgreSQL (artifacts served): every run
    is there and FINISHED; their throughput against one writer alone, measured just before."""
    from mlflow.tracking import MlflowClient
    from postgres_support import mlflow_on_postgres, postgres_server

    with postgres_server() as pg, mlflow_on_postgres(pg, tmp_path / "served",
                                                     workers=2) as url:
        client = MlflowClient(tracking_uri=url)
        exp_id = client.create_experiment("bench")
        alone, done1, errors1 = write_concurrently(url, exp_id, 1, RUNS_PER_WRITER)
        many, done16, errors16 = write_concurrently(url, exp_id, WRITERS, RUNS_PER_WRITER)
        stored = client.search_runs([exp_id], max_results=5000)
        expected = RUNS_PER_WRITER * (1 + WRITERS)
        finished = {r.info.run_id for r in stored if r.info.status == "FINISHED"}
        lost = expected - len(finished & set(done1 + done16))
        rate1, rate16 = len(done1) / alone, len(done16) / many
        print(f"\nmlflow server on PostgreSQL: 1 writer {rate1:.1f} runs/s; {WRITERS} writers "
              f"{rate16:.1f} runs/s ({len(done16)} runs in {many:.1f} s), {lost} lost runs; "
              f"{load()}")
        assert not errors1 and not errors16, (errors1 + errors16)[:3]
        assert lost == 0 and len(stored) == expected
        assert rate16 / rate1 > 1.0, (rate1, rate16)
