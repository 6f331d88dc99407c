"""Plugin registry: kinds, config groups, stages and components, found by kind and name.

Plugins are packages that declare a module in the ``robodiag.plugins`` entry-point group;
importing that module declares the plugin's kinds (`kind`) and config groups (`config_group`)
and runs the ``@component`` / ``@stage`` decorators below. First-party plugins use exactly the
same path as third-party ones. Nothing here imports a callable named by config: config only
ever names a registered entry. A plugin that fails to load is named in one warning line and
skipped (`broken()`); only a run that needs one of its entries fails.
"""

from __future__ import annotations

import inspect
import sys
import typing
from collections.abc import Callable, Mapping
from dataclasses import is_dataclass
from typing import Any

from robodiag.errors import ConfigError
from robodiag.interfaces import check_protocol, value_fits
from robodiag.plain import as_dict
from robodiag.plain import quote as _quote
from robodiag.registry_types import (
    ContractError,
    Entry,
    GroupDef,
    KindDef,
    StageDef,
    StageProtocol,
)
from robodiag.searchpath import ENTRY_POINT_GROUP, plugin_entry_points, plugin_packages

__all__ = ["ENTRY_POINT_GROUP", "ContractError", "check_component", "component", "config_group",
           "create", "create_from_config", "get", "kind", "names", "robot_section", "stage"]


CORE = "core"
_kinds: dict[str, KindDef] = {
    "stage": KindDef("stage", "a step of a pipeline: run(inputs, cfg, ctx) -> outputs",
                     StageProtocol, CORE),
}
_groups: dict[str, GroupDef] = {}
_robot_sections: dict[str, tuple[type, str]] = {}
_entries: dict[tuple[str, str], Entry] = {}
_pending: list[tuple[str, str, Any]] = []  # registered before their kind was declared
_broken: dict[str, str] = {}
_dists: dict[str, str] = {}  # plugin -> distribution that installed it
_loaded = False  # load_plugins started
_done = False  # every plugin module imported: a kind no plugin declared is an error now


def _plugin_of(module: str) -> str:
    """The plugin (entry-point name) whose package holds `module`; else its top-level name."""
    top = module.split(".")[0]
    if top == "robodiag":
        return CORE
    for name, package in plugin_packages().items():
        if package == top:
            return name
    return top


def _owner() -> str:
    """The plugin of the module calling a declaration (two frames up)."""
    frame = sys._getframe(2)
    return _plugin_of(frame.f_globals.get("__name__", ""))


def kind(name: str, description: str, protocol: type | None = None,
         check: Callable[[Any], None] | None = None) -> None:
    """Declare a component kind: a short description and the typing.Protocol of its interface.

    Components registered under it are checked against the protocol (`check_component`).
    `check(component)`, if given, judges each configured component before any work (its
    parameters against the constraints of what it builds, e.g.
    :func:`robodiag.validate.check_estimator`); a ValueError becomes one config error line.
    """
    plugin = _owner()
    existing = _kinds.get(name)
    if existing is not None and existing.plugin != plugin:
        raise ValueError(f"kind '{name}' declared twice (plugins {existing.plugin}, {plugin})")
    _kinds[name] = KindDef(name, description, protocol, plugin, check)
    waiting = [p for p in _pending if p[0] == name]
    _pending[:] = [p for p in _pending if p[0] != name]
    for kind_name, entry_name, obj in waiting:
        try:
            _register(kind_name, entry_name, obj)
        except ContractError as exc:  # the waiting component's plugin is at fault, not this one
            module = getattr(obj, "__module__", "")
            if _plugin_of(module) == plugin:
                raise
            _fail(_plugin_of(module), module, exc)


def config_group(name: str, *, schema: type | None = None, kind: str | None = None,
                 default: str | None = "default") -> None:
    """Declare a config group the plugin owns: a settings `schema` or a component `kind`.

    A settings group's options are ``<plugin package>/conf/<name>/*.yaml`` merged onto the
    schema's defaults (option ``default`` is the schema itself); a component group's options
    are YAML presets plus one ``{name: X}`` option per registered component of its kind.
    `default` is the option in every run's defaults list (None: none; a robot config then
    selects one with ``- /<name>: <option>``).
    """
    if schema is not None and not is_dataclass(schema):
        raise TypeError(f"config group '{name}': schema must be a dataclass")
    if (schema is None) == (kind is None):
        raise TypeError(f"config group '{name}': give exactly one of schema= or kind=")
    plugin = _owner()
    existing = _groups.get(name)
    if existing is not None and existing.plugin != plugin:
        raise ValueError(f"config group '{name}' declared twice (plugins {existing.plugin}, "
                         f"{plugin})")
    _groups[name] = GroupDef(name, plugin, schema, kind, default)


def robot_section(name: str, schema: type) -> None:
    """Declare a section of the robot description that a plugin reads (``robot.<name>``)."""
    _robot_sections[name] = (schema, _owner())


def kinds() -> dict[str, KindDef]:
    """Every declared kind (after loading the plugins)."""
    load_plugins()
    return dict(_kinds)


def groups() -> dict[str, GroupDef]:
    """Every config group the loaded plugins declared."""
    load_plugins()
    return dict(_groups)


def robot_sections() -> dict[str, type]:
    """Robot-description sections declared by plugins: name -> schema dataclass."""
    load_plugins()
    return {name: schema for name, (schema, _plugin) in _robot_sections.items()}


def broken() -> dict[str, str]:
    """Plugins that failed to load: entry-point name -> the reason (one line)."""
    load_plugins()
    return dict(_broken)


def check_component(kind_name: str, obj: Any) -> None:
    """Check that `obj` fulfils the interface of `kind_name`; ContractError saying what lacks.

    In the spirit of scikit-learn's ``check_estimator``: the kind's protocol methods and
    attributes exist, each method takes the protocol's positional arguments and needs no
    more, and a component's constructor takes keyword parameters only (no ``*args``), so
    config can set each by name.
    """
    definition = _kinds.get(kind_name)
    if definition is None:
        raise ContractError(f"unknown kind '{kind_name}'; declared kinds: {', '.join(_kinds)}")
    label = f"{kind_name} '{getattr(obj, 'name', getattr(obj, '__name__', obj))}'"
    target: object  # what the protocol judges: the stage's function or the component class
    if kind_name == "stage":
        if not isinstance(obj, StageDef):
            raise ContractError(f"{label}: a stage is registered with @stage, got {obj!r}")
        for what in ("needs", "makes"):
            for key, value in getattr(obj, what).items():
                if not isinstance(key, str) or not isinstance(value, str):
                    raise ContractError(f"{label}: {what} must map artifact names to type "
                                        f"names (str: str), got {key!r}: {value!r}")
        target = obj.fn
    else:
        if not inspect.isclass(obj):
            raise ContractError(f"{label}: a component must be a class, got {obj!r}")
        target = obj
        init = () if obj.__init__ is object.__init__ else (
            inspect.signature(obj.__init__).parameters.values())
        if any(p.kind is p.VAR_POSITIONAL for p in init):
            raise ContractError(f"{label}: the constructor must take keyword parameters, "
                                "not *args (config sets each parameter by name)")
    if definition.protocol is not None:
        check_protocol(label, kind_name, target, definition.protocol)


def _register(kind_name: str, name: str, obj: Any) -> None:
    if kind_name not in _kinds:
        if _done:
            raise ContractError(f"unknown plugin kind '{kind_name}'; kinds: {', '.join(_kinds)}"
                                " (a plugin declares its kinds with robodiag.registry.kind)")
        _pending.append((kind_name, name, obj))  # its kind may come from a plugin not yet loaded
        return
    check_component(kind_name, obj)
    key = (kind_name, name)
    module = getattr(obj, "__module__", None) or getattr(getattr(obj, "fn", None), "__module__", "")
    if isinstance(obj, StageDef):
        module = obj.fn.__module__
    if key in _entries and _entries[key].module != module:
        raise ValueError(f"{kind_name} '{name}' registered twice ({_entries[key].module}, "
                         f"{module})")
    doc = inspect.getdoc(obj if not isinstance(obj, StageDef) else obj.fn) or ""
    plugin = _plugin_of(module)
    _entries[key] = Entry(kind_name, name, obj, module, doc.splitlines()[0] if doc else "",
                          plugin, _dists.get(plugin, "robodiag" if plugin == CORE else plugin))


def component(kind: str, name: str) -> Callable[[type], type]:
    """Class decorator: register a component class under `kind`/`name`.

    The class is checked against the kind's protocol (`check_component`): a class that lacks
    an interface method is refused here, with a clear message, not later inside a stage.
    """

    def decorate(cls: type) -> type:
        setattr(cls, "registered_name", name)  # noqa: B010 (not an attribute `type` declares)
        _register(kind, name, cls)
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
    fleet_wide: bool = False,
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
            fleet_wide=fleet_wide,
        )
        _register("stage", name, definition)
        return definition

    return decorate


def _drop_plugin(plugin: str) -> None:
    """Forget what a plugin registered before it failed (a half-loaded plugin is not used)."""
    for key in [k for k, e in _entries.items() if e.plugin == plugin]:
        del _entries[key]
    for name in [g for g, d in _groups.items() if d.plugin == plugin]:
        del _groups[name]
    for name in [k for k, d in _kinds.items() if d.plugin == plugin]:
        del _kinds[name]
    _pending[:] = [p for p in _pending if _plugin_of(getattr(p[2], "__module__", "")) != plugin]


def load_plugins() -> None:
    """Import every module of the ``robodiag.plugins`` entry-point group, once.

    A plugin whose import raises is named in one warning line on stderr and skipped; so is
    one whose components do not fulfil their kinds' interfaces or name an undeclared kind.
    """
    global _loaded, _done
    if _loaded:
        return
    _loaded = True  # set first: a plugin module that asks the registry does not recurse
    eps = sorted(plugin_entry_points(), key=lambda e: (e.name != CORE, e.name))
    for ep in eps:
        _dists[ep.name] = ep.dist.name if ep.dist is not None else ep.name
    for ep in eps:
        try:
            ep.load()
        except Exception as exc:  # a broken third-party plugin must not hide the others
            _fail(ep.name, ep.value, exc)
    for kind_name, name, obj in list(_pending):
        plugin = _plugin_of(getattr(obj, "__module__", "") or obj.fn.__module__)
        if plugin not in _broken:
            _fail(plugin, getattr(obj, "__module__", ""), ContractError(
                f"{kind_name} '{name}' has a kind no plugin declares"))
    _pending.clear()
    _done = True


def _fail(plugin: str, where: str, exc: BaseException) -> None:
    reason = " ".join(f"{type(exc).__name__}: {exc}".split())
    _broken[plugin] = reason
    _drop_plugin(plugin)
    print(f"robodiag: warning: plugin '{plugin}' ({where}) failed to load and is skipped: "
          f"{reason}", file=sys.stderr)


def names(kind: str) -> list[str]:
    """Registered names of one kind, sorted."""
    load_plugins()
    return sorted(n for k, n in _entries if k == kind)


def _broken_note() -> str:
    if not _broken:
        return ""
    listed = "; ".join(f"{p}: {why}" for p, why in sorted(_broken.items()))
    return f" (plugins that failed to load: {listed})"


def get(kind: str, name: str) -> Entry:
    """The entry `kind`/`name`; ConfigError listing the registered names if absent."""
    load_plugins()
    if kind not in _kinds:
        raise ConfigError(f"unknown plugin kind '{kind}'; kinds: {', '.join(_kinds)}"
                          + _broken_note())
    entry = _entries.get((kind, name))
    if entry is None:
        choices = ", ".join(names(kind)) or "none registered"
        raise ConfigError(f"unknown {kind} {_quote(name)}; registered {kind} plugins: {choices}"
                          + _broken_note())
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


def check_params(kind: str, name: str, params: Mapping[str, Any], where: str = "") -> None:
    """ConfigError naming the key, value and allowed keys if `params` do not fit `kind`/`name`."""
    allowed = parameters(kind, name)
    cls = get(kind, name).obj
    hints = typing.get_type_hints(cls.__init__) if hasattr(cls, "__init__") else {}
    place = f" in {where}" if where else ""
    for key, value in params.items():
        if key not in allowed:
            raise ConfigError(
                f"unknown parameter {_quote(key)}{place} for {kind} '{name}'; "
                f"allowed: {', '.join(allowed) or 'none'}"
            )
        annotation = hints.get(key, allowed[key].annotation)
        if not value_fits(value, annotation):
            tname = getattr(annotation, "__name__", str(annotation))
            raise ConfigError(
                f"wrong type for '{key}'{place}: {_quote(value)} is not {tname} ({kind} '{name}')"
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
    from omegaconf import DictConfig

    params = as_dict(cfg) if isinstance(cfg, DictConfig) else dict(cfg)
    if "name" not in params:
        raise ConfigError(f"{where or kind}: missing 'name'; registered: {', '.join(names(kind))}")
    name = params.pop("name")
    check_params(kind, name, params, where)
    return get(kind, name).obj(**params)


def describe() -> dict[str, list[tuple[str, str, str, str]]]:
    """Every registered entry by kind: (name, parameters with defaults, first doc line,
    registering plugin and distribution)."""
    load_plugins()
    listing: dict[str, list[tuple[str, str, str, str]]] = {}
    for (kind_name, name), entry in sorted(_entries.items()):
        if kind_name == "stage":
            sd: StageDef = entry.obj
            params = f"needs {', '.join(sd.needs) or '-'}; makes {', '.join(sd.makes) or '-'}"
        else:
            parts = []
            for p in parameters(kind_name, name).values():
                default = "" if p.default is inspect.Parameter.empty else f"={p.default!r}"
                parts.append(f"{p.name}{default}")
            params = ", ".join(parts)
        origin = entry.plugin if entry.package == entry.plugin else (
            f"{entry.plugin}, {entry.package}")
        listing.setdefault(kind_name, []).append((name, params, entry.doc, origin))
    return listing
