"""One reader for every settings group: a config node onto its settings dataclass.

The dataclass is the single source of a group's keys, types and defaults; YAML presets and the
command line only override. `read_settings` checks a node once, in one place: unknown keys (at
any depth) are named with the allowed ones, each value is checked against its field's type
(``int``, ``float``, ``bool``, ``str``, ``X | None``, ``list[X]``, ``tuple[X, ...]``,
``dict[str, X]``, ``Literal[...]``, nested settings dataclasses; ``Any`` is not checked), and
the dataclass is built. Range and cross-key checks stay with the group's owner.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Mapping
from dataclasses import MISSING, Field, fields, is_dataclass
from functools import cache
from typing import TYPE_CHECKING, Any, TypeVar, Union, get_args, get_origin

from robodiag.errors import ConfigError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

T = TypeVar("T", bound="DataclassInstance")

_NONE = type(None)


@cache
def field_types(schema: type) -> dict[str, Any]:
    """The resolved type of each field of the dataclass `schema`."""
    return typing.get_type_hints(schema)


def describe(hint: Any) -> str:
    """A short, user-facing name of a field type (``float | None``, ``list[int]``, ...)."""
    if hint is Any:
        return "any"
    if hint is _NONE:
        return "null"
    origin, args = get_origin(hint), get_args(hint)
    if origin is Union or origin is types.UnionType:
        return " | ".join(describe(a) for a in args)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (list, tuple, dict):
        inner = ", ".join("..." if a is Ellipsis else describe(a) for a in args)
        return f"{origin.__name__}[{inner}]" if inner else origin.__name__
    if is_dataclass(hint):
        return "mapping"
    return getattr(hint, "__name__", str(hint))


def _bad(where: str, hint: Any, value: Any) -> ConfigError:
    return ConfigError(f"{where}: expected {describe(hint)}, got {value!r}")


def _value(value: Any, hint: Any, where: str) -> Any:
    """`value` checked against `hint` (containers rebuilt, nested settings built)."""
    if hint is Any or isinstance(hint, TypeVar):
        return value
    origin, args = get_origin(hint), get_args(hint)
    if origin is Union or origin is types.UnionType:
        if value is None and _NONE in args:
            return None
        options = [a for a in args if a is not _NONE]
        if len(options) == 1 and (is_dataclass(options[0]) or get_origin(options[0]) in (
                list, tuple, dict)) and isinstance(value, (Mapping, list, tuple)):
            return _value(value, options[0], where)  # its own error names the inner key
        for arg in options:
            try:
                return _value(value, arg, where)
            except ConfigError:
                continue
        raise _bad(where, hint, value)
    if origin is typing.Literal:
        if value in args:
            return value
        raise _bad(where, hint, value)
    if is_dataclass(hint) and isinstance(hint, type):
        if isinstance(value, hint):
            return value
        if not isinstance(value, Mapping):
            raise _bad(where, hint, value)
        return read_settings(value, hint, where)
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise _bad(where, hint, value)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise _bad(where, hint, value)
            pairs = enumerate(zip(value, args, strict=True))
            items = [_value(v, a, f"{where}[{i}]") for i, (v, a) in pairs]
        else:
            item = args[0] if args else Any
            items = [_value(v, item, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict or hint is dict:
        if not isinstance(value, Mapping):
            raise _bad(where, hint, value)
        item = args[1] if len(args) == 2 else Any
        return {k: _value(v, item, f"{where}.{k}") for k, v in value.items()}
    if hint is bool:
        if isinstance(value, bool):
            return value
        raise _bad(where, hint, value)
    if hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise _bad(where, hint, value)
    if hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise _bad(where, hint, value)
    if hint is str:
        if isinstance(value, str):
            return value
        raise _bad(where, hint, value)
    if isinstance(hint, type) and not isinstance(value, hint):
        raise _bad(where, hint, value)
    return value


def read_settings(node: Any, schema: type[T], group: str) -> T:
    """`node` (a DictConfig, a mapping, an instance of `schema` or None) as `schema`.

    ConfigError (one line) naming an unknown key of ``group`` with the allowed ones, or a value
    whose type does not match its field. Absent keys take the dataclass's defaults.
    """
    from omegaconf import DictConfig, OmegaConf

    if node is None:
        return schema()
    if isinstance(node, schema):
        return node
    values: Any = OmegaConf.to_container(node, resolve=True) if isinstance(
        node, DictConfig) else node
    if not isinstance(values, Mapping):
        raise ConfigError(f"{group}: expected a mapping of settings, got {values!r}")
    hints = field_types(schema)
    allowed = {f.name for f in fields(schema)}
    for key in values:
        if key not in allowed:
            raise ConfigError(f"unknown key '{group}.{key}'; allowed: "
                              f"{', '.join(sorted(allowed))}")
    built = {key: _value(value, hints[key], f"{group}.{key}") for key, value in values.items()}
    return schema(**built)


def default_of(f: Field) -> Any:
    """The default of dataclass field `f` (its factory called), or MISSING."""
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return MISSING
