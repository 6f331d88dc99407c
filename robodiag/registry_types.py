"""The registry's records: kinds, config groups, stages and registered entries."""

from __future__ import annotations

import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any


class ContractError(TypeError):
    """A component or stage does not fulfil its kind's interface (raised at registration)."""


@dataclass(frozen=True)
class KindDef:
    """A kind of component: what it is for and the interface (a typing.Protocol) it has."""

    name: str
    description: str
    protocol: type | None
    plugin: str
    #: judges a constructed component before any work; raises ValueError (or ConfigError)
    check: Callable[[Any], None] | None = None


@dataclass(frozen=True)
class GroupDef:
    """A config group owned by a plugin.

    Attributes:
        name: top-level config key and Hydra group (``my_settings``).
        plugin: the owning plugin.
        schema: settings dataclass (keys, types and defaults: the one source of truth), or None
            for a component group.
        kind: registry kind of a component group (``{name: <registered>, <param>: ...}``).
        default: option chosen unless the user picks another (``my_group: my_option``); for a
            settings group ``default`` is the schema's defaults. None: not in the defaults list
            (a robot config selects it, e.g. ``- /my_group: my_robot``).
    """

    name: str
    plugin: str
    schema: type | None = None
    kind: str | None = None
    default: str | None = None


@dataclass(frozen=True)
class StageDef:
    """A stage plugin: what it needs, what it makes, which config it reads.

    Attributes:
        name: registered name, ``<plugin>.<stage>`` by convention (``my_plugin.detect``).
        fn: ``fn(inputs: dict, cfg: DictConfig, ctx: StageContext) -> dict``.
        needs: artifact name -> artifact type it consumes.
        makes: artifact name -> artifact type it produces.
        config: config keys the stage reads, whole groups (``acquire``) or dotted sub-keys
            (``acquire.seed``); only these are passed in ``cfg`` and hashed into the
            fingerprint (``robodiag.stage_keys``).
        cache: reuse a finished result with the same fingerprint (``force=true`` recomputes).
        judges: the stage judges a robot (its summary has ``fault_detected``).
        check: optional ``check(cfg)`` that raises ConfigError for bad settings; the runner
            calls it for every planned stage before any stage runs.
        sources: optional ``sources(cfg) -> [path, ...]``: files the stage reads; their content
            hashes join the fingerprint, so a changed log file is never served from cache.
        fleet_wide: the stage works on the robot type across its units (e.g. training on a
            fleet): ``robot.unit`` is left out of its config and fingerprint, so every unit
            reuses its result; every other stage's result is its unit's own.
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
    fleet_wide: bool = False


class StageProtocol(typing.Protocol):
    """A stage: a pure ``fn(inputs, cfg, ctx) -> outputs`` (see StageDef)."""

    def __call__(self, inputs: dict, cfg: Any, ctx: Any) -> dict: ...


@dataclass(frozen=True)
class Entry:
    """A registered stage or component and the plugin (and distribution) that registered it."""

    kind: str
    name: str
    obj: Any
    module: str
    doc: str
    plugin: str = ""
    package: str = ""
