"""Command-line overrides as Hydra parses them: plain names, sweep variants, the launcher, and
Hydra's errors as one line."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from robodiag import launcher_ray
from robodiag.errors import ConfigError
from robodiag.hydra_node import LAUNCHERS
from robodiag.plain import PLAIN_NAME, PLAIN_PACKAGE, sanitise

MAX_SWEEP_COMPOSES = 64


def parse_overrides(overrides: Sequence[str]) -> list[Any]:
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        return OverridesParser.create().parse_overrides(list(overrides))
    except HydraException as exc:
        raise ConfigError(" ".join(str(exc).split())) from None


def check_override_names(parsed: Sequence[Any]) -> None:
    """Group options and packages on the command line are plain names.

    A dotted key (``a.b=...``) sets a value, judged in the composed config; any other key is a
    config group (or a top-level setting), whose every option must be a plain name.
    """
    for ov in parsed:
        key = ov.key_or_group
        if ov.package is not None and ov.package not in ("_global_", "") and (
                not PLAIN_PACKAGE.match(ov.package)):
            raise ConfigError(f"override '{ov.input_line}' is refused: a package is a plain "
                              "dotted name")
        if "." in key:
            continue
        if not all(PLAIN_NAME.match(part) for part in key.split("/")):
            raise ConfigError(f"override '{ov.input_line}' is refused: config groups are "
                              "plain names ([A-Za-z0-9_-])")
        for value in override_values(ov):
            if isinstance(value, str) and not PLAIN_NAME.match(value):
                raise ConfigError(
                    f"override '{ov.input_line}' is refused: option '{value}' is not a plain "
                    "name ([A-Za-z0-9_-]); put your own configs in a --config-dir")


def override_values(ov: Any) -> list[Any]:
    """The value(s) of an override: each value of a sweep, or the one value."""
    from hydra.core.override_parser.types import ValueType

    if ov.is_delete() and ov.value() is None:
        return []
    if ov.is_sweep_override():
        if ov.value_type == ValueType.GLOB_CHOICE_SWEEP:
            raise ConfigError(f"override '{ov.input_line}': glob sweeps are not supported; "
                              "list the options (a,b,c)")
        return list(ov.sweep_string_iterator())
    value = ov.value()
    return [value] if not isinstance(value, (list, dict)) else []


def sweep_variants(parsed: Sequence[Any]) -> list[list[str]]:
    """Override lists without sweeps: each value of every sweep once (first of the others)."""
    plain: list[str] = []
    sweeps: list[tuple[int, list[str]]] = []
    for i, ov in enumerate(parsed):
        if ov.is_sweep_override():
            prefix = ov.input_line.split("=", 1)[0]
            sweeps.append((i, [f"{prefix}={v}" for v in override_values(ov)]))
            plain.append("")
        else:
            plain.append(ov.input_line)
    if not sweeps:
        return [plain]
    base = list(plain)
    for i, options in sweeps:
        base[i] = options[0]
    variants = []
    for i, options in sweeps:
        for option in options:
            variant = list(base)
            variant[i] = option
            variants.append(variant)
    if len(variants) > MAX_SWEEP_COMPOSES:
        raise ConfigError(f"a sweep of {len(variants)} values is more than robodiag checks "
                          f"({MAX_SWEEP_COMPOSES}); split it into several commands")
    unique = {tuple(v): v for v in variants}
    return list(unique.values())


def launcher_choice(parsed: Sequence[Any]) -> str:
    """The launcher the command line asks for (basic unless ``hydra/launcher=...``)."""
    choice = "basic"
    for ov in parsed:
        if ov.key_or_group == "hydra/launcher":
            values = override_values(ov)
            if len(values) != 1:
                raise ConfigError("hydra/launcher takes one launcher, not a sweep")
            choice = str(values[0])
    if choice not in LAUNCHERS:
        raise ConfigError(f"hydra/launcher={choice} is refused: choose one of "
                          f"{', '.join(LAUNCHERS)}")
    if choice == "ray":
        launcher_ray.check_installed()
    return choice


def hydra_error_line(exc: BaseException) -> str:
    """A Hydra/OmegaConf error as one line: what, where, and the choices Hydra knows."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException) and exc.missing_cfg_file:
        group, _, option = exc.missing_cfg_file.rpartition("/")
        options = ", ".join(o for o in (exc.options or []) if not o.endswith("_schema"))
        if group:
            plus = "+" if group == "robot" else ""  # robot is added to the defaults
            hint = f"{plus}{group}=<name>"
            return f"unknown {group} '{option}'; choices: {options or 'none'} ({hint})"
    text = " ".join(str(exc).split())
    cause = exc.__cause__
    key = getattr(cause, "full_key", None)
    if key and "not in" in str(cause):
        from robodiag.validate import allowed_keys_hint

        return sanitise(f"unknown config key '{key}'; {allowed_keys_hint(key)}")
    if cause is not None and str(cause) and str(cause) not in text:
        text += " (" + " ".join(str(cause).split()) + ")"
    return sanitise(text.replace("Error merging override ", "bad override "))
