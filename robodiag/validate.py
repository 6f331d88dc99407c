"""Checks of the composed config, before anything runs (the command line and Hydra's own
node: robodiag.guard)."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from functools import partial
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from robodiag import registry
from robodiag.errors import ConfigError
from robodiag.plain import quote, sanitise, scan_callables

#: Stages that need no robot.
ROBOTLESS_STAGES = ("plugins", "compare")


def plain_dict(node: DictConfig, resolve: bool = False) -> dict[str, Any]:
    """`node` as a plain dict (its values resolved if `resolve`)."""
    content = OmegaConf.to_container(node, resolve=resolve)
    assert isinstance(content, dict)
    return {str(key): value for key, value in content.items()}


def _canonical(value: Any) -> Any:
    """`value` (plain containers and scalars) as nested tuples that tell types apart (1, 1.0,
    True and '1' differ) and do not depend on the order of a mapping's keys."""
    if isinstance(value, dict):
        return ("dict", tuple(sorted(((repr(k), _canonical(v)) for k, v in value.items()))))
    if isinstance(value, (list, tuple)):
        return ("list", tuple(_canonical(v) for v in value))
    return (type(value).__qualname__, repr(value))


def digest(value: Any) -> str:
    """A digest of the content of `value`: equal for equal settings, whatever their order."""
    if isinstance(value, (DictConfig, ListConfig)):
        value = OmegaConf.to_container(value, resolve=False)
    return hashlib.sha256(repr(_canonical(value)).encode()).hexdigest()


class Judgements:
    """The checks a judgement has passed, each by a digest of exactly the settings it reads:
    the jobs of a sweep that give a check the same settings are judged by it once. A check
    that fails is never recorded, so every job that would fail it fails it."""

    def __init__(self) -> None:
        self._passed: set[tuple[str, str]] = set()
        #: the planned stages of a run, by a digest of its pipeline and stage
        self.plans: dict[str, Any] = {}

    def once(self, check: str, reads: Any, run: Callable[[], Any]) -> None:
        """Run `run` (the check named `check`) unless it passed on equal `reads` before."""
        key = (check, digest(reads))
        if key not in self._passed:
            run()
            self._passed.add(key)

    def passed(self, check: str, reads: Any) -> None:
        """Record that `check` passed on `reads` (it ran elsewhere)."""
        self._passed.add((check, digest(reads)))


def group_options(group: str) -> list[str]:
    """Options of a config group, from every search path (including --config-dir)."""
    from hydra.core.global_hydra import GlobalHydra

    gh = GlobalHydra.instance()
    if not gh.is_initialized():
        return []
    return sorted(
        o for o in gh.config_loader().get_group_options(group) if not o.endswith("_schema")
    )


def allowed_keys_hint(full_key: str) -> str:
    """'allowed: ...' for the parent of a dotted key, when the parent has a schema."""
    import typing
    from dataclasses import fields

    from robodiag.schema import root_schema

    schema: Any = root_schema()
    for part in full_key.split(".")[:-1]:
        field_type = typing.get_type_hints(schema).get(part)
        if not hasattr(field_type, "__dataclass_fields__"):
            return "check the spelling in the config file or override"
        schema = field_type
    return "allowed: " + ", ".join(f.name for f in fields(schema))


def check_group_schemas(cfg: DictConfig, judgements: Judgements | None = None) -> None:
    """Merge the core's groups (robot, task) onto their schemas: a typo or wrong type is named.

    The plugins' settings groups are typed in the root schema, so Hydra checks them while it
    composes.
    """
    from robodiag.robot.schema import core_schemas

    judgements = judgements or Judgements()
    for group, schema in core_schemas().items():
        node = cfg.get(group)
        if isinstance(node, DictConfig):
            judgements.once(f"schema:{group}", node, partial(_check_schema, group, schema, node))


def _check_schema(group: str, schema: Any, node: DictConfig) -> None:
    from omegaconf.errors import OmegaConfBaseException

    try:  # onto a template of its own: OmegaConf.merge would copy the template first
        OmegaConf.structured(schema).merge_with(node)
    except OmegaConfBaseException as exc:
        key = f"{group}.{exc.full_key}" if getattr(exc, "full_key", None) else group
        reason = str(exc).splitlines()[0]
        raise ConfigError(sanitise(f"bad config at '{key}': {reason}")) from None


def check_finite(node: Any, path: str = "") -> None:
    """ConfigError naming the first setting that is NaN or infinite, at any depth.

    No robodiag setting means anything when it is not finite, and NaN slips through every
    ``value < low`` range check (the comparison is false), so NaN/inf are refused up front.
    """
    if isinstance(node, (DictConfig, ListConfig)):
        node = OmegaConf.to_container(node, resolve=False)
    if isinstance(node, dict):
        for key, value in node.items():
            check_finite(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            check_finite(value, f"{path}[{i}]")
    elif isinstance(node, float) and not math.isfinite(node):
        raise ConfigError(f"config value '{path}' is {node}; every numeric setting must be a "
                          f"finite number (set {path}=<number>)")


def pipeline_stages(cfg: DictConfig) -> list[str]:
    """The stages `+stage=` may choose: the chosen pipeline's, plus the core's built-in ones."""
    from robodiag.pipeline import BUILTIN_STAGES

    stages = cfg.pipeline.get("stages") or {}
    return [*stages, *(s for s in BUILTIN_STAGES if s not in stages)]


def check_config(cfg: DictConfig, judgements: Judgements | None = None,
                 plain: dict[str, Any] | None = None) -> None:
    """Validate a composed config: robot and stage chosen, no forbidden keys, components known.

    With `judgements`, a group's schema and a component's parameters are judged once for
    equal settings (a sweep's jobs). `plain`: `cfg` as plain containers, unresolved, if the
    caller has it (``OmegaConf.to_container(cfg)``)."""
    from dataclasses import fields

    from robodiag.schema import component_groups, root_schema

    judgements = judgements or Judgements()
    if plain is None:
        plain = plain_dict(cfg)
    scan_callables(plain)
    check_finite(plain)
    known = {f.name for f in fields(root_schema())} | {"stage"}
    for key in map(str, cfg.keys()):
        if key not in known:
            raise ConfigError(f"unknown config key '{key}'; {allowed_keys_hint(key)}")
    stage = cfg.get("stage")
    robot = cfg.get("robot")
    if stage not in ROBOTLESS_STAGES and not isinstance(robot, DictConfig):
        choices = ", ".join(group_options("robot")) or "none installed"
        if robot is not None:
            raise ConfigError(f"robot is {quote(robot)}, not a robot description (a robot "
                              f"config file holds a mapping); choices: {choices} "
                              "(+robot=<name>)")
        raise ConfigError(f"no robot chosen: add +robot=<name>; choices: {choices}")
    if not stage:
        raise ConfigError(
            f"no stage chosen: add +stage=<name>; pipeline '{cfg.pipeline.name}' has "
            f"{', '.join(pipeline_stages(cfg))}"
        )
    if not isinstance(stage, str):
        raise ConfigError(f"+stage={quote(stage)}: a stage is a name; choices: "
                          f"{', '.join(pipeline_stages(cfg))}")
    stages = cfg.pipeline.get("stages") or {}
    if stage not in ROBOTLESS_STAGES and stage not in stages:
        raise ConfigError(
            f"unknown stage '{stage}': pipeline '{cfg.pipeline.name}' has "
            f"{', '.join(pipeline_stages(cfg))} (+stage=<name>, or another pipeline=...)"
        )
    check_group_schemas(cfg, judgements)
    if isinstance(robot, DictConfig):
        from robodiag.robot.schema import check_unit

        check_unit(robot.get("unit"))
    for group, kind in component_groups().items():
        node = cfg.get(group)
        if node is None:
            continue
        if not isinstance(node, DictConfig) or not isinstance(node.get("name"), str):
            raise ConfigError(
                f"config group '{group}' must be {{name: <registered {kind}>, ...}}; "
                f"registered: {', '.join(registry.names(kind)) or 'none'}"
            )
        params = plain_dict(node, resolve=True)
        judgements.once(f"params:{group}", params, partial(_check_params, group, kind, params))


def _check_params(group: str, kind: str, settings: dict[str, Any]) -> None:
    params = dict(settings)
    name = params.pop("name")
    registry.check_params(kind, name, params, where=f"'{group}'")


def check_components(cfg: DictConfig, groups: set[str],
                     judgements: Judgements | None = None) -> None:
    """Build the components configured in `groups` (those the planned stages read), so their
    constructors judge their parameters, then run their kinds' own checks (e.g.
    scikit-learn's parameter constraints, which import a library): before any work. With
    `judgements`, once for equal parameters."""
    from robodiag.schema import component_groups

    judgements = judgements or Judgements()
    for group, kind in component_groups().items():
        node = cfg.get(group)
        if group in groups and isinstance(node, DictConfig):
            params = plain_dict(node, resolve=True)
            name = str(params.pop("name"))
            judgements.once(f"component:{group}", (name, params),
                            partial(check_component, group, kind, name, params))


def check_component(group: str, kind: str, name: str, params: dict[str, Any]) -> None:
    """Build one configured component and run its kind's check; a ValueError as one line.
    A component that can judge its own config (e.g. a rule base: ``validate_config``) does
    so here, before anything runs, not after the first stages have spent their time."""
    check = registry.kinds()[kind].check
    try:
        component = registry.get(kind, name).obj(**params)
        if check is not None:
            check(component)
        if hasattr(component, "validate_config"):
            component.validate_config()
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"bad parameter in '{group}' ({kind} '{name}'): "
                          f"{sanitise(str(exc), 240)}; set {group}.<parameter>=<allowed value>"
                          ) from None


def check_estimator(estimator: Any) -> None:
    """Check a scikit-learn estimator's parameters, and those of every estimator nested in it
    (a Pipeline's steps), against their ``_parameter_constraints``, as ``fit`` would first.

    Raises scikit-learn's InvalidParameterError (a ValueError) naming the parameter.
    """
    nested = [v for v in estimator.get_params(deep=True).values()
              if hasattr(v, "_validate_params")]
    for est in [estimator, *nested]:
        if hasattr(est, "_validate_params"):
            est._validate_params()
