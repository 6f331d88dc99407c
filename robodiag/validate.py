"""Checks of the command line and of the composed config, before anything runs."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from robodiag import registry
from robodiag.errors import ConfigError

#: Keys through which Hydra or OmegaConf could import and call arbitrary code.
FORBIDDEN_KEYS = ("_target_", "_partial_", "_args_", "_recursive_", "_convert_")

#: Stages that need no robot.
ROBOTLESS_STAGES = ("plugins", "compare")


#: The only Hydra settings the command line may change; the rest (callbacks, logging handlers,
#: search path) can make Hydra import and call code.
HYDRA_ALLOWED = (
    "hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir", "hydra.launcher.n_jobs",
    "hydra.job.chdir", "hydra.verbose", "hydra/launcher",
)
#: Launchers `hydra/launcher=` may select.
LAUNCHERS = ("basic", "joblib")


def _refuse(arg: str, why: str) -> ConfigError:
    return ConfigError(f"override '{arg}' is refused: {why}")


#: Hydra flags that add or replace config directories, and whether robodiag allows them.
CONFIG_DIR_FLAGS = {"--config-dir": True, "-cd": True, "--config-path": False, "-cp": False}


def _config_dirs(argv: Sequence[str]) -> list[str]:
    """Directories given with --config-dir/-cd; ConfigError for --config-path/-cp."""
    dirs = []
    for i, arg in enumerate(argv):
        flag, eq, value = arg.partition("=")
        if flag not in CONFIG_DIR_FLAGS:
            continue
        if not CONFIG_DIR_FLAGS[flag]:
            raise _refuse(arg, "robodiag's primary config is fixed; add your own config "
                               "files with --config-dir DIR")
        value = value if eq else (argv[i + 1] if i + 1 < len(argv) else "")
        if not value:
            raise ConfigError(f"{flag} needs a directory, e.g. {flag} my_conf")
        dirs.append(value)
    return dirs


def _hydra_reference(entry: Any) -> bool:
    """Whether a defaults-list entry selects a group of Hydra's own (``hydra/...``)."""
    keys = entry.keys() if isinstance(entry, dict) else [entry]
    for key in keys:
        name = str(key).split()[-1] if str(key).split() else ""  # drop override / optional
        group, _, package = name.lstrip("/").partition("@")
        if group == "hydra" or group.startswith("hydra/") or package == "hydra" or (
            package.startswith("hydra.")
        ):
            return True
    return False


def check_config_dir(directory: str) -> None:
    """Refuse a user config directory whose files could set Hydra's own config or `_target_`.

    Hydra reads --config-dir files before robodiag sees the composed config, and a file that
    reaches ``hydra.callbacks`` makes Hydra import and call what it names. So, up front: no
    ``hydra/`` folder, no ``@package hydra...`` header, no top-level ``hydra`` key, no defaults
    entry pointing into hydra's groups, no `_target_`-like key anywhere.
    """
    from pathlib import Path

    import yaml

    root = Path(directory)
    if not root.is_dir():
        raise ConfigError(f"--config-dir {directory}: no such directory")
    for path in sorted(root.rglob("*.y*ml")):
        rel = path.relative_to(root)
        where = f"--config-dir file {path}"
        if "hydra" in rel.parts[:-1]:
            raise ConfigError(f"{where} is refused: a user config dir may not hold Hydra's "
                              "own groups (hydra/...)")
        text = path.read_text(encoding="utf-8", errors="replace")
        for line in text.splitlines():
            if line.replace(" ", "").startswith("#@package") and "hydra" in line:
                raise ConfigError(f"{where} is refused: '{line.strip()}' would set Hydra's "
                                  "own config; use a robodiag package")
        try:
            node = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{where} is not valid YAML ({' '.join(str(exc).split())})"
                              ) from None
        if isinstance(node, dict):
            if "hydra" in node:
                raise ConfigError(f"{where} is refused: its top-level key 'hydra' would set "
                                  "Hydra's own config")
            defaults = node.get("defaults") or []
            for entry in defaults if isinstance(defaults, list) else [defaults]:
                if _hydra_reference(entry):
                    raise ConfigError(f"{where} is refused: defaults entry {entry!r} selects "
                                      "one of Hydra's own groups")
        scan_forbidden(node, prefix=f"{where}: ")


def check_argv(argv: Sequence[str]) -> None:
    """Refuse overrides that could make Hydra import a callable (`_target_`, callbacks, ...)."""
    for directory in _config_dirs(argv):
        check_config_dir(directory)
    skip_next = False
    for arg in argv:
        if skip_next:
            skip_next = False
            continue
        if arg in CONFIG_DIR_FLAGS:
            skip_next = True  # its directory was checked above
            continue
        if arg.startswith("-") and not arg.startswith("--"):
            continue  # -m, -c ...: Hydra's own flags
        key, _, value = arg.partition("=")
        key = key.lstrip("+~")
        group, _, package = key.partition("@")
        if any(p in FORBIDDEN_KEYS for p in key.replace("@", ".").replace("/", ".").split(".")):
            raise _refuse(arg, "components are chosen by registered name (e.g. rules=nelson), "
                               "never by _target_")
        for name in (group, package):
            if name == "hydra" or name.startswith(("hydra.", "hydra/")):
                if name not in HYDRA_ALLOWED:
                    raise _refuse(arg, "the command line may set only "
                                       f"{', '.join(HYDRA_ALLOWED)} of Hydra's settings")
                if name == "hydra/launcher" and value not in LAUNCHERS:
                    raise _refuse(arg, f"hydra/launcher must be one of {', '.join(LAUNCHERS)}")


def scan_forbidden(node: Any, path: str = "", prefix: str = "") -> None:
    """Raise if any key of a config (composed, or plain YAML data) is `_target_`-like."""
    if isinstance(node, (DictConfig, ListConfig)) and node._is_none():
        return  # a typed Optional node set to null (e.g. `list[int] | None`)
    if isinstance(node, DictConfig):
        items = ((key, node._get_node(key)) for key in node.keys())
    elif isinstance(node, dict):
        items = iter(node.items())
    elif isinstance(node, ListConfig):
        items = ((f"[{i}]", v) for i, v in enumerate(node._iter_ex(resolve=False)))
    elif isinstance(node, list):
        items = ((f"[{i}]", v) for i, v in enumerate(node))
    else:
        return
    for key, value in items:
        where = f"{path}{key}" if str(key).startswith("[") else (
            f"{path}.{key}" if path else str(key))
        if key in FORBIDDEN_KEYS:
            raise ConfigError(
                f"{prefix}config key '{where}' is refused: components are chosen by "
                "registered name, never by _target_"
            )
        scan_forbidden(value, where, prefix)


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


def check_group_schemas(cfg: DictConfig) -> None:
    """Merge the core's groups (robot, task) onto their schemas: a typo or wrong type is named.

    The plugins' settings groups are typed in the root schema, so Hydra checks them while it
    composes.
    """
    from omegaconf.errors import OmegaConfBaseException

    from robodiag.robot.schema import core_schemas

    for group, schema in core_schemas().items():
        node = cfg.get(group)
        if not isinstance(node, DictConfig):
            continue
        try:
            OmegaConf.merge(OmegaConf.structured(schema), node)
        except OmegaConfBaseException as exc:
            key = f"{group}.{exc.full_key}" if getattr(exc, "full_key", None) else group
            reason = str(exc).splitlines()[0]
            raise ConfigError(f"bad config at '{key}': {reason}") from None


def pipeline_stages(cfg: DictConfig) -> list[str]:
    """The stages `+stage=` may choose: the chosen pipeline's, plus the core's built-in ones."""
    from robodiag.pipeline import BUILTIN_STAGES

    stages = cfg.pipeline.get("stages") or {}
    return [*stages, *(s for s in BUILTIN_STAGES if s not in stages)]


def check_config(cfg: DictConfig) -> None:
    """Validate a composed config: robot and stage chosen, no forbidden keys, components known."""
    from dataclasses import fields

    from robodiag.schema import component_groups, root_schema

    scan_forbidden(cfg)
    known = {f.name for f in fields(root_schema())} | {"stage"}
    for key in cfg.keys():
        if key not in known:
            raise ConfigError(f"unknown config key '{key}'; {allowed_keys_hint(str(key))}")
    stage = cfg.get("stage")
    robot = cfg.get("robot")
    if stage not in ROBOTLESS_STAGES and not isinstance(robot, DictConfig):
        choices = ", ".join(group_options("robot")) or "none installed"
        if robot is not None:
            raise ConfigError(f"unknown robot '{robot}'; choices: {choices} (+robot=<name>)")
        raise ConfigError(f"no robot chosen: add +robot=<name>; choices: {choices}")
    if not stage:
        raise ConfigError(
            f"no stage chosen: add +stage=<name>; pipeline '{cfg.pipeline.name}' has "
            f"{', '.join(pipeline_stages(cfg))}"
        )
    if not isinstance(stage, str):
        raise ConfigError(f"+stage={stage!r}: a stage is a name; choices: "
                          f"{', '.join(pipeline_stages(cfg))}")
    stages = cfg.pipeline.get("stages") or {}
    if stage not in ROBOTLESS_STAGES and stage not in stages:
        raise ConfigError(
            f"unknown stage '{stage}': pipeline '{cfg.pipeline.name}' has "
            f"{', '.join(pipeline_stages(cfg))} (+stage=<name>, or another pipeline=...)"
        )
    check_group_schemas(cfg)
    for group, kind in component_groups().items():
        node = cfg.get(group)
        if node is None:
            continue
        if not isinstance(node, DictConfig) or not isinstance(node.get("name"), str):
            raise ConfigError(
                f"config group '{group}' must be {{name: <registered {kind}>, ...}}; "
                f"registered: {', '.join(registry.names(kind)) or 'none'}"
            )
        params = OmegaConf.to_container(node, resolve=True)
        name = params.pop("name")
        registry.check_params(kind, name, params, where=f"'{group}'")
        # Components that can judge their own config (e.g. a rule base) do so before
        # anything runs, not after the first stages have spent their time.
        component = registry.get(kind, name).obj
        if hasattr(component, "validate_config"):
            component(**params).validate_config()
