"""Configs as YAML text, exactly as ``OmegaConf.to_yaml`` writes them, sooner.

``OmegaConf.to_yaml`` turns a config node into plain containers and writes them with PyYAML's
pure-Python emitter and OmegaConf's representers (text that reads as a bool or a number is
quoted). libyaml's emitter (PyYAML's C extension, when installed) writes the same text about
three times faster for the containers :func:`libyaml_writes_alike` accepts; any other is
written by OmegaConf's own dumper. tests/test_config_yaml.py compares the two emitters on the
project's configs and on generated ones, and shows the cases where they differ.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path
from typing import Any

#: The longest key given to libyaml: PyYAML's emitter writes a key of 123 characters or more
#: as an explicit ``? key`` and libyaml does not.
MAX_KEY = 100

#: Printable ASCII (no tab, no line break): text both emitters quote and fold alike.
_ASCII = re.compile(r"[ -~]*")

_SCALARS = (bool, int, float, type(None))


def libyaml_writes_alike(container: Any) -> bool:
    """Whether libyaml's emitter writes the plain `container` as PyYAML's does: a mapping of
    mappings, lists and scalars (bool, int, float, None, printable-ASCII text), its keys ints
    or printable-ASCII text of 1 to :data:`MAX_KEY` characters, no container twice."""
    if type(container) is not dict:
        return False
    seen: set[int] = set()

    def alike(node: Any) -> bool:
        kind = type(node)
        if kind is str:
            return _ASCII.fullmatch(node) is not None
        if kind in _SCALARS:
            return True
        if kind is not dict and kind is not list:
            return False
        if id(node) in seen:  # written once, then referred to (an alias)
            return False
        seen.add(id(node))
        if kind is list:
            return all(alike(value) for value in node)
        return all((type(key) is int or (type(key) is str and 0 < len(key) <= MAX_KEY
                                         and _ASCII.fullmatch(key) is not None))
                   and alike(value) for key, value in node.items())

    return alike(container)


@cache
def _dumpers() -> tuple[Any, Any]:
    """OmegaConf's YAML dumper, and the same representers on libyaml's emitter (None when
    PyYAML has no C extension)."""
    import yaml
    from omegaconf._utils import get_omega_conf_dumper

    python = get_omega_conf_dumper()
    if not getattr(yaml, "__with_libyaml__", False):
        return python, None
    fast = type("OmegaConfCDumper", (yaml.CDumper,), {
        "yaml_representers": dict(python.yaml_representers),
        "yaml_multi_representers": dict(python.yaml_multi_representers)})
    return python, fast


def yaml_text(container: Any) -> str:
    """A plain config (``OmegaConf.to_container(node)``) as ``OmegaConf.to_yaml`` writes its
    node: an Enum member by its name, as ``enum_to_str=True`` gives it."""
    return _written(container, enums_named=False)


def node_yaml(node: Any) -> str:
    """``OmegaConf.to_yaml(node)``: a config node as YAML, interpolations kept."""
    from omegaconf import OmegaConf

    return _written(OmegaConf.to_container(node, resolve=False, enum_to_str=True),
                    enums_named=True)


def _written(container: Any, enums_named: bool) -> str:
    """`container` as YAML: by libyaml's emitter where it writes alike, else by OmegaConf's
    dumper, every Enum by its name (`enums_named`: they are already)."""
    import yaml

    python, fast = _dumpers()
    if fast is not None and libyaml_writes_alike(container):
        dumper = fast
    else:
        dumper = python
        if not enums_named:
            container = _enum_names(container)
    return str(yaml.dump(container, default_flow_style=False, allow_unicode=True,
                         sort_keys=False, Dumper=dumper))


def _enum_names(value: Any) -> Any:
    """A copy of `value` with every Enum member (a value or a key) replaced by its name, each
    container its own (one met twice is written twice, as OmegaConf writes it)."""
    from enum import Enum

    if isinstance(value, Enum):
        return value.name
    if isinstance(value, dict):
        return {_enum_names(k): _enum_names(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_enum_names(v) for v in value]
    return value


def save_node(node: Any, filename: str, folder: Path) -> None:
    """Write ``OmegaConf.to_yaml(node)`` to `folder`/`filename` (the folder made if
    missing), as Hydra saves a job's configs."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / filename, "w", encoding="utf-8") as file:
        file.write(node_yaml(node))



def save_job_configs_with_libyaml() -> None:
    """From now on in this process, Hydra's job writes its ``config.yaml``, ``hydra.yaml`` and
    ``overrides.yaml`` with :func:`save_node`: the same text as its own ``_save_config`` (the
    same arguments), by libyaml where it writes alike. Set once, for every thread and job
    alike (nothing to restore); under a Hydra release other than
    :data:`robodiag.hydra_runtime.TUNED_HYDRA` nothing changes. The command line's tuning
    (robodiag.command_tuning) applies it."""
    import hydra
    from hydra.core import utils

    from robodiag.hydra_runtime import TUNED_HYDRA

    if hydra.__version__.startswith(TUNED_HYDRA):
        utils._save_config = save_node  # type: ignore[assignment]
