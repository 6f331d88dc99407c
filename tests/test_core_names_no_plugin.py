"""The core (robodiag/) names no first-party plugin and none of their settings keys.

A first-party plugin is one the robodiag distribution itself installs (pyproject entry
points); its settings keys are the config groups it declares and the fields of their schemas.
Checked in the core's code, docstrings and comments: no plugin package or stage name
(``robodiag_spc``, ``spc.detect``); in its code: no string literal or attribute that is one of
their settings keys (``"reference_cycles"``, ``cfg.spc``). Keys the core's own schemas also
have (``name``, ``seed``, ...), the Recording's fields, label keys and channel kinds are the core's.
"""

from __future__ import annotations

import io
import re
import tokenize
from dataclasses import fields, is_dataclass
from pathlib import Path

from robodiag import registry
from robodiag.models import SPEC_KEYS, VERSION_INFO_KEYS
from robodiag.recording import LABEL_KEYS
from robodiag.robot import schema as robot_schema
from robodiag.schema import RobodiagSchema
from robodiag.searchpath import plugin_packages

CORE = Path(__file__).resolve().parents[1] / "robodiag"


def _field_names(schema: type, seen: set[type] | None = None) -> set[str]:
    import typing

    seen = seen if seen is not None else set()
    if schema in seen:
        return set()
    seen.add(schema)
    names = set()
    for f in fields(schema):
        names.add(f.name)
        hint = typing.get_type_hints(schema).get(f.name)
        for t in (hint, *typing.get_args(hint)):
            if is_dataclass(t):
                names |= _field_names(t, seen)
    return names


def _first_party() -> tuple[set[str], set[str], set[str]]:
    """(plugin names, their packages, their settings keys)."""
    from importlib.metadata import entry_points

    plugins = {ep.name for ep in entry_points(group="robodiag.plugins")
               if ep.dist is not None and ep.dist.name == "robodiag" and ep.name != "core"}
    packages = {plugin_packages()[p] for p in plugins}
    keys: set[str] = set()
    for name, group in registry.groups().items():
        if group.plugin in plugins:
            keys.add(name)
            if group.schema is not None:
                keys |= _field_names(group.schema)
    from robodiag.recording import CHANNEL_KINDS, ChannelSpec, Recording

    for name, (schema, plugin) in registry._robot_sections.items():  # e.g. robot.twin
        if plugin in plugins:
            keys |= {name} | _field_names(schema)
    core_keys = _field_names(RobodiagSchema) | set(LABEL_KEYS) | set(CHANNEL_KINDS)
    core_keys |= _field_names(Recording) | _field_names(ChannelSpec)
    core_keys |= {n for t in (list, dict, str) for n in dir(t)}  # e.g. list.index
    core_keys |= {n for n in dir(registry) if not n.startswith("_")}  # e.g. registry.kinds()
    # the core's model-registry contract (a stage's `model` output and what loading returns)
    core_keys |= set(SPEC_KEYS) | set(VERSION_INFO_KEYS)
    for schema in vars(robot_schema).values():
        if is_dataclass(schema):
            core_keys |= _field_names(schema)
    return plugins, packages, keys - core_keys


def _offences(path: Path, plugins: set[str], packages: set[str], keys: set[str]) -> list[str]:
    text = path.read_text()
    found = []
    names = "|".join(sorted(map(re.escape, plugins)))
    # a plugin name as a module path (spc.detect), not an attribute of another (skops.io.load)
    pattern = re.compile(rf"\b({'|'.join(map(re.escape, sorted(packages)))})\b"
                         rf"|(?<![.\w])({names})\.\w")
    for number, line in enumerate(text.splitlines(), 1):
        if pattern.search(line):
            found.append(f"{path.name}:{number}: names a plugin: {line.strip()}")
    tokens = list(tokenize.generate_tokens(io.StringIO(text).readline))
    for i, tok in enumerate(tokens):
        if tok.type == tokenize.STRING:
            value = tok.string.strip("rbfuRBFU").strip("'\"")
            if value in keys:
                found.append(f"{path.name}:{tok.start[0]}: settings key {tok.string}")
        if tok.type == tokenize.NAME and tok.string in keys and i and tokens[i - 1].string == ".":
            found.append(f"{path.name}:{tok.start[0]}: settings key .{tok.string}")
    return found


def test_the_core_names_no_first_party_plugin_or_settings_key():
    plugins, packages, keys = _first_party()
    assert {"sim", "fpde", "spc", "health"} <= plugins
    assert {"spc", "reference_cycles", "alarm_level", "judge", "rules", "twin"} <= keys
    offences = [o for path in sorted(CORE.rglob("*.py"))
                for o in _offences(path, plugins, packages, keys)]
    config = (CORE.parent / "conf" / "config.yaml").read_text()
    offences += [f"config.yaml: key {k}" for k in keys if re.search(rf"^\s*{k}:", config, re.M)]
    assert offences == []


def test_the_check_finds_a_plugin_name_and_a_key(tmp_path):
    plugins, packages, keys = _first_party()
    probe = tmp_path / "probe.py"
    probe.write_text('"""Runs spc.detect."""\nimport robodiag_spc\nx = cfg.spc\ny = "judge"\n')
    found = _offences(probe, plugins, packages, keys)
    assert len(found) == 4, found
