"""Runs through MLflow's client: for a tracking server, and for a SQLite store that robodiag's
direct SQL paths do not handle (``robodiag.store_sqlite``). Same interface as ``SqliteRuns``."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any


class ClientRuns:
    """Look-ups and run records through an ``MlflowClient``, for one experiment."""

    def __init__(self, uri: str, experiment_id: str) -> None:
        from mlflow.tracking import MlflowClient

        self.client = MlflowClient(tracking_uri=uri)
        self.experiment_id = experiment_id

    def create_run(self, run_name: str, tags: Mapping[str, str]) -> str:
        return str(self.client.create_run(self.experiment_id, run_name=run_name,
                                          tags=dict(tags)).info.run_id)

    def log_batch(self, run_id: str, metrics: Mapping[str, float] | None = None,
                  params: Mapping[str, str] | None = None,
                  tags: Mapping[str, str] | None = None) -> None:
        import time

        from mlflow.entities import Metric, Param, RunTag

        now = int(time.time() * 1000)
        metric_items = [Metric(k, float(v), now, 0) for k, v in (metrics or {}).items()]
        param_items = [Param(k, str(v)[:6000]) for k, v in (params or {}).items()]
        tag_items = [RunTag(k, str(v)) for k, v in (tags or {}).items()]
        for start in range(0, max(len(metric_items), len(param_items), 1), 100):
            self.client.log_batch(run_id, metrics=metric_items[start : start + 100],
                                  params=param_items[start : start + 100],
                                  tags=tag_items if start == 0 else [])

    def log_dataset(self, run_id: str, dataset: Any) -> None:
        from mlflow.entities import Dataset, DatasetInput, InputTag

        entity = Dataset(name=dataset.name, digest=dataset.digest,
                         source_type=dataset.source_type, source=dataset.source,
                         schema=dataset.schema, profile=dataset.profile)
        self.client.log_inputs(run_id, datasets=[DatasetInput(
            entity, tags=[InputTag("mlflow.data.context", dataset.context)])])

    def set_terminated(self, run_id: str, status: str) -> None:
        self.client.set_terminated(run_id, status=status)

    def artifact_uri(self, run_id: str) -> str:
        return str(self.client.get_run(run_id).info.artifact_uri)

    def run_tags(self, run_id: str) -> dict[str, str]:
        return dict(self.client.get_run(run_id).data.tags)

    def run_metrics(self, run_id: str) -> dict[str, float]:
        return dict(self.client.get_run(run_id).data.metrics)

    def find_tagged(self, key: str, value: str, computed_tag: str) -> str | None:
        query = (f"tags.`{key}` = '{value}' and tags.`{computed_tag}` = 'true' "
                 "and attributes.status = 'FINISHED'")
        runs = self.client.search_runs([self.experiment_id], query, max_results=1,
                                       order_by=["attributes.start_time DESC"])
        return str(runs[0].info.run_id) if runs else None

    def running(self, tag: str | None = None, value: str | None = None,
                started_before: int | None = None) -> list[tuple[str, dict[str, str]]]:
        query = "attributes.status = 'RUNNING'"
        if tag is not None:
            quoted = str(value).replace("'", "\\'")
            query += f" and tags.`{tag}` = '{quoted}'"
        if started_before is not None:
            query += f" and attributes.start_time < {started_before}"
        runs = self.client.search_runs([self.experiment_id], query, max_results=1000)
        return [(run.info.run_id, dict(run.data.tags)) for run in runs]

    def log_artifacts(self, run_id: str, directory: Path, under: str | None = None) -> None:
        self.client.log_artifacts(run_id, str(directory), under)

    def download_artifacts(self, run_id: str, path: str, destination: Path) -> Path:
        return Path(self.client.download_artifacts(run_id, path, str(destination)))

    def close(self) -> None:
        return None


def make_runs(uri: str, experiment_id: str, db: Path | None, experiment: str) -> Any:
    """The direct SQL runs of a SQLite store at the template's revision, else the client's."""
    if db is not None:
        from robodiag.store_sqlite import SqliteRuns

        runs = SqliteRuns.open(db, experiment)
        if runs is not None:
            return runs
    return ClientRuns(uri, experiment_id)
