"""Does an object fulfil an interface: a kind's protocol, a constructor's parameter types."""

from __future__ import annotations

import inspect
import types
import typing
from collections.abc import Mapping
from typing import Any

from robodiag.registry_types import ContractError


def protocol_members(protocol: type) -> dict[str, Any]:
    """Public methods and attributes a protocol requires: name -> function or annotation."""
    members: dict[str, Any] = {}
    for base in reversed(protocol.__mro__):
        if base in (object, typing.Protocol, typing.Generic):
            continue
        for key, value in vars(base).items():
            if not key.startswith("_") and callable(value):
                members[key] = value
        for key in getattr(base, "__annotations__", {}):
            if not key.startswith("_"):
                members.setdefault(key, None)
    if "__call__" in vars(protocol):
        members["__call__"] = vars(protocol)["__call__"]
    return members


def positional(fn: Any, drop_self: bool) -> tuple[int, int, bool]:
    """(required positional, total positional, takes *args) parameters of `fn`."""
    params = list(inspect.signature(fn).parameters.values())
    if drop_self and params:
        params = params[1:]
    pos = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    required = [p for p in pos if p.default is p.empty]
    varargs = any(p.kind is p.VAR_POSITIONAL for p in params)
    return len(required), len(pos), varargs


def check_protocol(label: str, kind_name: str, target: Any, protocol: type) -> None:
    """ContractError unless `target` has every member of `protocol`, each method taking the
    protocol's positional arguments and needing no more."""
    for member, spec in protocol_members(protocol).items():
        have = target if member == "__call__" else getattr(target, member, None)
        if have is None and member not in dir(target):
            what = "method" if callable(spec) else "attribute"
            raise ContractError(f"{label} lacks the {what} '{member}' of the {kind_name} "
                                f"interface ({protocol.__name__}); add it")
        if not callable(spec):
            continue
        if not callable(have):
            raise ContractError(f"{label}: '{member}' must be a method ({protocol.__name__})")
        need_req, need_pos, _ = positional(spec, drop_self=True)
        has_req, has_pos, has_var = positional(have, drop_self=kind_name != "stage")
        if has_req > need_req or (has_pos < need_pos and not has_var):
            raise ContractError(
                f"{label}: {member}{inspect.signature(have)} does not match the "
                f"{kind_name} interface {member}{inspect.signature(spec)} ({protocol.__name__})"
            )


def value_fits(value: Any, annotation: Any) -> bool:
    if annotation is inspect.Parameter.empty or annotation is Any:
        return True
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, getattr(types, "UnionType", None)):
        return any(value_fits(value, a) for a in typing.get_args(annotation))
    if annotation is type(None):
        return value is None
    if annotation is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if annotation is bool:
        return isinstance(value, bool)
    if annotation is str:
        return isinstance(value, str)
    if origin in (list, tuple, typing.Sequence) or annotation in (list, tuple):
        return isinstance(value, (list, tuple))
    if origin in (dict, typing.Mapping) or annotation is dict:
        return isinstance(value, Mapping)
    return True
