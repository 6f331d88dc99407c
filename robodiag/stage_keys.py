"""The settings a stage reads: its declared config keys, whole groups or dotted sub-keys.

A stage declares ``config=("robot", "acquire.seed", "acquire.diagnostic")``: a name without a
dot is a whole top-level group, a dotted path one setting (or section) inside it. The stage
is given exactly these parts of the resolved config, and only they are hashed into its
fingerprint, so a setting it does not read (``acquire.cycles`` for a stage that reads only
``acquire.seed``) never recomputes it. A settings reader fills what the stage was not given
with its defaults: a stage must declare every setting whose value it uses.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import is_dataclass
from types import UnionType
from typing import Any, Union, get_args, get_origin

from omegaconf import DictConfig, OmegaConf


def key_groups(keys: Iterable[str]) -> set[str]:
    """The top-level groups `keys` read from (``acquire`` for ``acquire.seed``)."""
    return {key.split(".", 1)[0] for key in keys}


def _paths(keys: Iterable[str]) -> dict[str, list[str]]:
    """First part -> the rest of each path under it ('' for the whole node), in order."""
    paths: dict[str, list[str]] = {}
    for key in keys:
        head, _, rest = key.partition(".")
        paths.setdefault(head, []).append(rest)
    return paths


def _masked(node: DictConfig, keys: Iterable[str]) -> DictConfig:
    paths = {k: rest for k, rest in _paths(keys).items() if k in node
             and ("" in rest or isinstance(node[k], DictConfig))}  # no sub-key of a value
    out = OmegaConf.masked_copy(node, list(paths))
    for name, rests in paths.items():
        if "" not in rests:
            out[name] = _masked(node[name], rests)
    return out


def select_keys(resolved: DictConfig, keys: Iterable[str]) -> DictConfig:
    """The parts of the resolved config `resolved` that `keys` name (absent ones left out);
    for top-level keys only, the same node as ``OmegaConf.masked_copy`` of them."""
    return _masked(resolved, keys)


def select_plain(resolved: dict[str, Any], keys: Iterable[str]) -> dict[str, Any]:
    """:func:`select_keys` of a resolved config given as plain dicts: the same parts, in the
    same order, without building a config node of the whole (the values are not copied)."""
    paths = _paths(keys)
    out: dict[str, Any] = {}
    for name, value in resolved.items():
        rests = paths.get(name)
        if rests is None:
            continue
        if "" in rests:
            out[name] = value
        elif isinstance(value, dict):  # no sub-key of a value
            out[name] = select_plain(value, rests)
    return out


def _unwrapped(hint: Any) -> Any:
    """`hint` without ``None`` in a union (``TaskSchema | None`` -> ``TaskSchema``)."""
    if get_origin(hint) in (Union, UnionType):
        rest = [a for a in get_args(hint) if a is not type(None)]
        return rest[0] if len(rest) == 1 else hint
    return hint


def undeclared_setting(key: str, schema: type) -> str | None:
    """The first part of the dotted `key` that is no field of the settings dataclasses of
    `schema` (the root config's), as ``group.key``; None when every part is one or the path
    goes on into a free-form mapping that has no fields to check."""
    from robodiag.settings import field_types

    hint: Any = schema
    parts = key.split(".")
    for depth, part in enumerate(parts):
        if not (isinstance(hint, type) and is_dataclass(hint)):
            return None
        hints = field_types(hint)
        if part not in hints:
            return ".".join(parts[:depth + 1])
        hint = _unwrapped(hints[part])
    return None


#: The stage definitions whose declared keys passed :func:`check_declared`, by id (the value
#: keeps each alive, so no other object takes its id). The root schema is fixed per process.
_declared_ok: dict[int, Any] = {}


def check_declared(definitions: Iterable[Any]) -> None:
    """Every dotted config key the stage definitions declare names a setting of its group
    (where the group's settings are a dataclass); PipelineError naming the plugin if not.
    Each definition is checked once per process."""
    from robodiag.errors import PipelineError
    from robodiag.schema import root_schema

    schema = root_schema()
    for sd in definitions:
        if _declared_ok.get(id(sd)) is sd:
            continue
        for key in sd.config:
            bad = undeclared_setting(key, schema) if "." in key else None
            if bad is not None:
                raise PipelineError(
                    f"stage plugin '{sd.name}' declares config key '{key}', but '{bad}' is no "
                    f"setting of its group; fix the key in the plugin's @stage(config=...)")
        _declared_ok[id(sd)] = sd
