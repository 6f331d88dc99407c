"""Structured-config schemas, registered in Hydra's ConfigStore, and the pipeline group.

The core's schema (`RobodiagSchema`) types only the core's keys. Each plugin declares the
config groups it owns (`robodiag.registry.config_group`); `root_schema()` adds one field per
group to the core's: a settings group typed by its dataclass (its defaults are the group's
defaults), a component group (``{name: <registered>, <param>: ...}``) untyped, its parameters
checked against the registered component's signature (robodiag.validate). The defaults list of
the installed plugins' groups is generated (`plugin_defaults`), so `conf/config.yaml` names
none of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, make_dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from omegaconf import MISSING, OmegaConf

from robodiag.paths import conf_dir, pipelines_dir

#: The name under which the generated defaults list of the plugins' groups is stored.
PLUGIN_DEFAULTS = "robodiag_plugins"


@dataclass
class TrackingSchema:
    """``tracking``: where runs are logged. The default is the embedded MLflow store, a SQLite
    file with an artifact folder beside it (no server needed); ``tracking=server``: a shared
    MLflow tracking server at ``uri``; ``tracking=none``: nothing logged, no result reused."""

    backend: str = "sqlite"  # sqlite | server | none
    path: str = "outputs/mlflow.db"  # the SQLite file (backend sqlite)
    artifacts: str | None = None  # artifact folder; null: mlartifacts beside the SQLite file
    uri: str | None = None  # the server's http(s) address (backend server)
    # tracking=server without tracking.uri: the local YAML file that holds it (`uri: ...`)
    uri_file: str = "~/.robodiag/tracking.yaml"
    experiment: str = "robodiag"
    # runs still RUNNING after this many hours were killed: the next run marks them FAILED
    stale_after_hours: float | None = 24.0
    # the port `mlflow ui` serves the embedded store on, for the printed links
    ui_port: int = 5000


@dataclass
class PipelineSchema:
    name: str = MISSING
    description: str = ""
    stages: dict[str, str] = field(default_factory=dict)
    # after stage X: [{when: <summary key or config path>, run: <stage>}, ...]; first true wins
    follow_ups: dict[str, Any] = field(default_factory=dict)


@dataclass
class ScheduleSchema:
    """``schedule``: when health evaluation is due (pipeline follow-ups), from the robot's
    operating-hours counter."""

    # operating hours since the last health evaluation; null: a unit's (robot.unit) are
    # added up from the store (the session_hours of its runs since one found health due)
    work_hours: float | None = None
    session_hours: float = 0.0  # hours the robot worked since its previous run (recorded)
    health_every_work_hours: float = 500.0
    health_due: Any = "${robodiag.at_least:${.work_hours},${.health_every_work_hours}}"


@dataclass
class CompareSchema:
    robot: str | None = None
    stage: str | None = None
    pipeline: str | None = None
    metric: str | None = None
    max_runs: int = 20
    order: str = "max"  # max: a higher metric is better (accuracy); min: lower (false alarms)
    where: Any = None  # key:value or [key:value, ...] on the runs' config choices and settings


@dataclass
class RobodiagSchema:
    """The core's keys. ``stage`` is not one: ``+stage=<name>`` adds it (a pipeline's stage)."""

    robot: Any = None
    pipeline: PipelineSchema = field(default_factory=PipelineSchema)
    tracking: TrackingSchema = field(default_factory=TrackingSchema)
    compare: CompareSchema = field(default_factory=CompareSchema)
    schedule: ScheduleSchema = field(default_factory=ScheduleSchema)
    force: bool = False  # recompute stage results even when a finished run has the same fingerprint
    fail_on_fault: bool = False  # exit code 3 when a judging stage detects a fault
    quiet: bool = False  # no progress output
    task: Any = None  # the robot's motion (robodiag.robot.motion), selected by the robot config
    # free settings of code that declares no config group (tests, scripts): ext.<name>.<key>
    ext: dict[str, Any] = field(default_factory=dict)


def component_groups() -> dict[str, str]:
    """Config groups whose node names a registered component: group -> registry kind."""
    from robodiag import registry

    return {name: g.kind for name, g in registry.groups().items() if g.kind is not None}


@lru_cache(maxsize=1)
def root_schema() -> type:
    """The core's schema plus one field per config group of the loaded plugins."""
    from robodiag import registry

    extra = []
    for name, group in sorted(registry.groups().items()):
        if group.schema is not None:
            extra.append((name, group.schema, field(default_factory=group.schema)))
        else:
            extra.append((name, Any, field(default=None)))
    return make_dataclass("RobodiagConfig", extra, bases=(RobodiagSchema,))


@lru_cache(maxsize=1)
def config_dirs() -> tuple[Path, ...]:
    """The core's config dir and the installed plugins' (as on Hydra's search path)."""
    from robodiag.searchpath import search_path_entries

    return (conf_dir(), *(Path(e.removeprefix("file://")) for e in search_path_entries()))


def _yaml_options(group: str) -> set[str]:
    """The options of `group` that a YAML file on the search path holds."""
    import os

    options: set[str] = set()
    for directory in config_dirs():
        try:
            with os.scandir(directory / group) as found:
                options.update(e.name[:-5] for e in found
                               if e.name.endswith(".yaml") and e.is_file())
        except (FileNotFoundError, NotADirectoryError):
            continue
    return options


def _plain_default(value: Any) -> tuple[bool, Any]:
    """(True, value as config data) for a constructor default config can hold."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return True, value
    if isinstance(value, (list, tuple)):
        items = [_plain_default(v) for v in value]
        return all(ok for ok, _ in items), [v for _, v in items]
    if isinstance(value, dict):
        pairs = {k: _plain_default(v) for k, v in value.items()}
        return all(isinstance(k, str) and ok for k, (ok, _) in pairs.items()), {
            k: v for k, (_, v) in pairs.items()}
    return False, None


def component_node(kind: str, name: str) -> dict[str, Any]:
    """``{name: X, <param>: <constructor default>, ...}``: the option of component X.

    The constructor is the one source of each default; the composed config shows every value
    that runs, and ``<group>.<param>=v`` overrides it without a ``+``.
    """
    import inspect

    from robodiag import registry

    node: dict[str, Any] = {"name": name}
    for param in registry.parameters(kind, name).values():
        if param.default is inspect.Parameter.empty:
            continue
        ok, value = _plain_default(param.default)
        if ok:
            node[param.name] = value
    return node


def plugin_defaults() -> list[dict[str, str]]:
    """The generated defaults list: ``tracking`` (its schema's backend) and the plugins' groups,
    ``[{<group>: <its default option>}, ...]``."""
    from robodiag import registry

    return [{"tracking": TrackingSchema.backend},
            *({name: g.default} for name, g in sorted(registry.groups().items())
              if g.default is not None)]


def register_configs() -> None:
    """Store the schemas, the plugins' groups and every shipped pipeline in the ConfigStore.

    Also registers the SearchPathPlugin that adds the plugins' config dirs, so a compose-API
    caller that calls this first sees the same config as ``@hydra.main``. A settings group's
    ``default`` option is its dataclass; a component group gets one
    option per registered component X that no YAML preset of that name shadows
    (`component_node`), so ``<group>=<any registered name>`` works without a YAML file.
    """
    from hydra.core.config_store import ConfigStore

    from robodiag import hydra_searchpath, registry
    from robodiag.searchpath import plugin_packages

    hydra_searchpath.register()
    if not OmegaConf.has_resolver("robodiag.at_least"):
        OmegaConf.register_new_resolver(  # unset work hours (null) are not known yet
            "robodiag.at_least", lambda a, b: a is not None and float(a) >= float(b))
    cs = ConfigStore.instance()
    cs.store(name="robodiag_schema", node=root_schema())
    cs.store(name=PLUGIN_DEFAULTS, node={"defaults": plugin_defaults()})
    for name, group in registry.groups().items():
        in_yaml = _yaml_options(name)
        if group.schema is not None and "default" not in in_yaml:
            cs.store(group=name, name="default", node=group.schema)
        if group.kind is not None:
            for option in registry.names(group.kind):
                # installed plugins' components only (not ones a script or test registers)
                installed = registry.get(group.kind, option).plugin in plugin_packages()
                if installed and option not in in_yaml:
                    cs.store(group=name, name=option, node=component_node(group.kind, option))
    cs.store(group="tracking", name="tracking_schema", node=TrackingSchema)
    # the default option, named by its backend: the schema's own defaults
    cs.store(group="tracking", name=TrackingSchema.backend, node=TrackingSchema)
    cs.store(group="pipeline", name="none", node=PipelineSchema(name="none"))
    for path in sorted(pipelines_dir().glob("*.yaml")):
        node = OmegaConf.load(path)
        cs.store(group="pipeline", name=path.stem, node=node)
