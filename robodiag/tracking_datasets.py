"""Recordings as MLflow dataset inputs: name, content digest, source run, channels, size."""

from __future__ import annotations

import json
from typing import Any, NamedTuple


class Dataset(NamedTuple):
    """The fields of an MLflow dataset and the context of its input."""

    name: str
    digest: str
    source_type: str
    source: str
    schema: str
    profile: str
    context: str = "recording"


def recording_dataset(name: str, digest: str, recording: Any, producer: str | None) -> Dataset:
    """The dataset of a recording artifact `name` with content `digest`, made by run
    `producer` (its source is that run's artifact)."""
    source = (f"runs:/{producer}/artifacts/{name}.rec.npz" if producer
              else f"robodiag:{name}")
    columns = [{"name": str(c.name), "type": "double"} for c in recording.channels]
    profile = {"n_cycles": int(recording.n_cycles), "n_samples": int(recording.n_samples),
               "n_channels": len(columns), "sample_time_s": float(recording.sample_time)}
    return Dataset(name=name, digest=digest[:36], source_type="robodiag_artifact",
                   source=json.dumps({"uri": source}),
                   schema=json.dumps({"mlflow_colspec": columns}),
                   profile=json.dumps(profile))
