"""Structured-config schemas, registered in Hydra's ConfigStore, and the pipeline group.

The root schema types every top-level key, so a typo'd or mistyped key is an error. Component
groups (`bounds`, `rules`, `fuzzy`, ...) are `{name: <registered>, <param>: ...}` nodes whose
parameters are checked against the registered component's signature (robodiag.validate).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING, OmegaConf

from robodiag.paths import pipelines_dir

#: Config groups whose node names a registered component: group -> registry kind.
COMPONENT_GROUPS: dict[str, str] = {
    "bounds": "bounds",
    "filter": "filter",
    "reaction": "reaction",
    "preprocess": "preprocess",
    "projection": "projection",
    "chart": "chart",
    "rules": "rules",
    "fuzzy": "fuzzy",
    "classifier": "classifier",
    "features": "features",
}


@dataclass
class TrackingSchema:
    backend: str = "sqlite"  # sqlite | server | none
    path: str = "outputs/mlflow.db"
    artifacts: str | None = None
    uri: str | None = None
    experiment: str = "robodiag"
    # runs still RUNNING after this many hours were killed: the next run marks them FAILED
    stale_after_hours: float | None = 24.0


@dataclass
class PipelineSchema:
    name: str = MISSING
    description: str = ""
    stages: dict[str, str] = field(default_factory=dict)
    # after stage X: [{when: <summary key or config path>, run: <stage>}, ...]; first true wins
    follow_ups: dict[str, Any] = field(default_factory=dict)


@dataclass
class ScheduleSchema:
    work_hours: float = 0.0  # operating hours since the last health evaluation
    health_every_work_hours: float = 500.0
    health_due: Any = "${robodiag.at_least:${.work_hours},${.health_every_work_hours}}"


@dataclass
class CompareSchema:
    robot: str | None = None
    stage: str | None = None
    pipeline: str | None = None
    metric: str | None = None
    max_runs: int = 20


@dataclass
class RobodiagSchema:
    robot: Any = None
    stage: str | None = None
    pipeline: PipelineSchema = field(default_factory=PipelineSchema)
    tracking: TrackingSchema = field(default_factory=TrackingSchema)
    compare: CompareSchema = field(default_factory=CompareSchema)
    schedule: ScheduleSchema = field(default_factory=ScheduleSchema)
    force: bool = False
    fail_on_fault: bool = False
    quiet: bool = False
    # groups owned by plugins; their content is validated by the plugin's schema or registry
    task: Any = None
    sensors: Any = None
    fault: Any = None
    acquire: Any = None
    data: Any = None
    bounds: Any = None
    filter: Any = None
    reaction: Any = None
    fpde: Any = None
    preprocess: Any = None
    projection: Any = None
    chart: Any = None
    rules: Any = None
    spc: Any = None
    fuzzy: Any = None
    health: Any = None
    classifier: Any = None
    features: Any = None
    evaluate: Any = None
    train: Any = None
    diagnose: Any = None
    scenarios: Any = None
    # settings of third-party plugins: ext.<plugin>.<key>
    ext: dict[str, Any] = field(default_factory=dict)


def register_configs() -> None:
    """Store the schemas and every shipped pipeline (group `pipeline`) in the ConfigStore."""
    from hydra.core.config_store import ConfigStore

    if not OmegaConf.has_resolver("robodiag.at_least"):
        OmegaConf.register_new_resolver("robodiag.at_least", lambda a, b: float(a) >= float(b))
    cs = ConfigStore.instance()
    cs.store(name="robodiag_schema", node=RobodiagSchema)
    cs.store(group="tracking", name="tracking_schema", node=TrackingSchema)
    cs.store(group="pipeline", name="none", node=PipelineSchema(name="none"))
    for path in sorted(pipelines_dir().glob("*.yaml")):
        node = OmegaConf.load(path)
        cs.store(group="pipeline", name=path.stem, node=node)
