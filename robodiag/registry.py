"""Plugin registry: every stage and component is found here by kind and registered name.

Plugins are packages that declare a module in the ``robodiag.plugins`` entry-point group;
importing that module runs the ``@component`` / ``@stage`` decorators below. First-party plugins
use exactly the same path as third-party ones. Nothing here imports a callable named by config:
config only ever names a registered entry.
"""

from __future__ import annotations

import inspect
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from robodiag.errors import ConfigError

ENTRY_POINT_GROUP = "robodiag.plugins"

#: Plugin kinds and what each is for (shown by ``+stage=plugins``).
KINDS: dict[str, str] = {
    "stage": "a step of a pipeline: run(inputs, cfg, ctx) -> outputs",
    "source": "reads real logs into Recordings",
    "fault": "a physical or sensor fault model of the digital twin",
    "controller": "a joint controller of the digital twin",
    "bounds": "bounds generator (FPDE)",
    "filter": "interval filter (FPDE)",
    "reasoner": "component-based fault reasoning (FPDE)",
    "sensor_check": "sensor plausibility checks",
    "reaction": "fault reaction policy",
    "preprocess": "channel preprocessing and normalisation",
    "projection": "projection of channels to a few components",
    "chart": "control chart",
    "rules": "run rules on a chart series",
    "features": "feature extraction for diagnosis",
    "classifier": "fault classifier",
    "index": "health index",
    "fuzzy": "fuzzy inference system",
}


@dataclass(frozen=True)
class StageDef:
    """A stage plugin: what it needs, what it makes, which config it reads.

    Attributes:
        name: registered name, e.g. ``spc.detect``.
        fn: ``fn(inputs: dict, cfg: DictConfig, ctx: StageContext) -> dict``.
        needs: artifact name -> artifact type it consumes.
        makes: artifact name -> artifact type it produces.
        config: top-level config keys the stage reads; only these are passed in ``cfg`` and
            hashed into the fingerprint.
        cache: reuse a finished result with the same fingerprint (``force=true`` recomputes).
        judges: the stage judges a robot (its summary has ``fault_detected``).
        check: optional ``check(cfg)`` that raises ConfigError for bad settings; the runner
            calls it for every planned stage before any stage runs.
        sources: optional ``sources(cfg) -> [path, ...]``: files the stage reads; their content
            hashes join the fingerprint, so a changed log file is never served from cache.
    """

    name: str
    fn: Callable[..., dict]
    needs: Mapping[str, str] = field(default_factory=dict)
    makes: Mapping[str, str] = field(default_factory=dict)
    config: tuple[str, ...] = ()
    cache: bool = True
    judges: bool = False
    doc: str = ""
    check: Callable[[Any], None] | None = None
    sources: Callable[[Any], list[str]] | None = None


@dataclass(frozen=True)
class Entry:
    kind: str
    name: str
    obj: Any
    module: str
    doc: str


_entries: dict[tuple[str, str], Entry] = {}
_loaded = False


def _register(kind: str, name: str, obj: Any) -> None:
    if kind not in KINDS:
        raise ValueError(f"unknown plugin kind '{kind}'; kinds: {', '.join(KINDS)}")
    key = (kind, name)
    module = getattr(obj, "__module__", None) or getattr(getattr(obj, "fn", None), "__module__", "")
    if key in _entries and _entries[key].module != module:
        raise ValueError(f"{kind} '{name}' registered twice ({_entries[key].module}, {module})")
    doc = inspect.getdoc(obj if not isinstance(obj, StageDef) else obj.fn) or ""
    _entries[key] = Entry(kind, name, obj, module, doc.splitlines()[0] if doc else "")


def component(kind: str, name: str) -> Callable[[type], type]:
    """Class decorator: register a component class under `kind`/`name`."""

    def decorate(cls: type) -> type:
        _register(kind, name, cls)
        cls.registered_name = name
        return cls

    return decorate


def stage(
    name: str,
    *,
    needs: Mapping[str, str] | None = None,
    makes: Mapping[str, str] | None = None,
    config: tuple[str, ...] = (),
    cache: bool = True,
    judges: bool = False,
    check: Callable[[Any], None] | None = None,
    sources: Callable[[Any], list[str]] | None = None,
) -> Callable[[Callable[..., dict]], StageDef]:
    """Function decorator: register a stage plugin (see StageDef)."""

    def decorate(fn: Callable[..., dict]) -> StageDef:
        definition = StageDef(
            name=name,
            fn=fn,
            needs=dict(needs or {}),
            makes=dict(makes or {}),
            config=tuple(config),
            cache=cache,
            judges=judges,
            doc=(inspect.getdoc(fn) or "").split("\n")[0],
            check=check,
            sources=sources,
        )
        _register("stage", name, definition)
        return definition

    return decorate


def load_plugins() -> None:
    """Import every module of the ``robodiag.plugins`` entry-point group, once."""
    global _loaded
    if _loaded:
        return
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()
        except Exception as exc:  # a broken third-party plugin must not hide the others
            raise ConfigError(
                f"plugin '{ep.name}' ({ep.value}) failed to load: {type(exc).__name__}: {exc}; "
                "reinstall it or uninstall it"
            ) from exc
    _loaded = True


def names(kind: str) -> list[str]:
    """Registered names of one kind, sorted."""
    load_plugins()
    return sorted(n for k, n in _entries if k == kind)


def get(kind: str, name: str) -> Entry:
    """The entry `kind`/`name`; ConfigError listing the registered names if absent."""
    load_plugins()
    if kind not in KINDS:
        raise ConfigError(f"unknown plugin kind '{kind}'; kinds: {', '.join(KINDS)}")
    entry = _entries.get((kind, name))
    if entry is None:
        choices = ", ".join(names(kind)) or "none registered"
        raise ConfigError(f"unknown {kind} '{name}'; registered {kind} plugins: {choices}")
    return entry


def get_stage(name: str) -> StageDef:
    return get("stage", name).obj


def parameters(kind: str, name: str) -> dict[str, inspect.Parameter]:
    """Constructor parameters of a component (what its config may set)."""
    obj = get(kind, name).obj
    if isinstance(obj, StageDef):
        return {}
    sig = inspect.signature(obj)
    return {
        p.name: p
        for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    }


def _type_ok(value: Any, annotation: Any) -> bool:
    if annotation is inspect.Parameter.empty or annotation is Any:
        return True
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, getattr(types, "UnionType", None)):
        return any(_type_ok(value, a) for a in typing.get_args(annotation))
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


def check_params(kind: str, name: str, params: Mapping[str, Any], where: str = "") -> None:
    """ConfigError naming the key, value and allowed keys if `params` do not fit `kind`/`name`."""
    allowed = parameters(kind, name)
    cls = get(kind, name).obj
    hints = typing.get_type_hints(cls.__init__) if hasattr(cls, "__init__") else {}
    place = f" in {where}" if where else ""
    for key, value in params.items():
        if key not in allowed:
            raise ConfigError(
                f"unknown parameter '{key}'{place} for {kind} '{name}'; "
                f"allowed: {', '.join(allowed) or 'none'}"
            )
        annotation = hints.get(key, allowed[key].annotation)
        if not _type_ok(value, annotation):
            tname = getattr(annotation, "__name__", str(annotation))
            raise ConfigError(
                f"wrong type for '{key}'{place}: {value!r} is not {tname} ({kind} '{name}')"
            )
    missing = [
        p.name
        for p in allowed.values()
        if p.default is inspect.Parameter.empty and p.name not in params
    ]
    if missing:
        raise ConfigError(f"{kind} '{name}'{place} needs parameter(s): {', '.join(missing)}")


def create(kind: str, name: str, **params: Any) -> Any:
    """Build the registered component `kind`/`name` with `params` (checked against its
    signature)."""
    check_params(kind, name, params)
    return get(kind, name).obj(**params)


def create_from_config(kind: str, cfg: Mapping[str, Any], where: str = "") -> Any:
    """Build a component from a config node ``{name: <registered name>, <param>: ...}``."""
    from omegaconf import DictConfig, OmegaConf

    params = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)
    if "name" not in params:
        raise ConfigError(f"{where or kind}: missing 'name'; registered: {', '.join(names(kind))}")
    name = params.pop("name")
    check_params(kind, name, params, where)
    return get(kind, name).obj(**params)


def describe() -> dict[str, list[tuple[str, str, str]]]:
    """Every registered plugin by kind: (name, parameters with defaults, first doc line)."""
    load_plugins()
    listing: dict[str, list[tuple[str, str, str]]] = {}
    for (kind, name), entry in sorted(_entries.items()):
        if kind == "stage":
            sd: StageDef = entry.obj
            params = f"needs {', '.join(sd.needs) or '-'}; makes {', '.join(sd.makes) or '-'}"
        else:
            parts = []
            for p in parameters(kind, name).values():
                default = "" if p.default is inspect.Parameter.empty else f"={p.default!r}"
                parts.append(f"{p.name}{default}")
            params = ", ".join(parts)
        listing.setdefault(kind, []).append((name, params, entry.doc))
    return listing
