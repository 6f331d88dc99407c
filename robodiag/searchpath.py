"""Config directories of the installed plugins: the entries robodiag adds to Hydra's search path.

Every package of the ``robodiag.plugins`` entry-point group that ships a ``conf/`` directory
inside itself gets it on the search path, so its config groups are selected by name
(``my_group=my_option``) with no ``--config-dir``. The directories are found without importing the
plugins (a broken plugin must not break composing a config): the entries are ``file://`` paths
of the package directories' ``conf`` folders. Hydra's ``@hydra.main`` and its compose API both
read them through the SearchPathPlugin of `robodiag.hydra_searchpath`, registered by
`robodiag.schema.register_configs()`; anything else that builds a search path (e.g. a
``hydra.searchpath`` list) uses `search_path_entries()`.
"""

from __future__ import annotations

import importlib.util
from functools import lru_cache
from pathlib import Path
from typing import Any

#: The entry-point group that names the plugin modules (one per plugin package).
ENTRY_POINT_GROUP = "robodiag.plugins"

#: The folder of a plugin package that holds its Hydra config groups.
CONF_DIR = "conf"


@lru_cache(maxsize=1)
def plugin_entry_points() -> tuple[Any, ...]:
    """The entry points of the installed plugins (one scan of the installed distributions)."""
    from importlib.metadata import entry_points

    return tuple(entry_points(group=ENTRY_POINT_GROUP))


@lru_cache(maxsize=1)
def plugin_packages() -> dict[str, str]:
    """Entry-point name -> top-level package of its module, for every installed plugin."""
    return {ep.name: ep.value.split(":")[0].split(".")[0] for ep in plugin_entry_points()}


def package_dir(package: str) -> Path | None:
    """The directory of a top-level package, found without importing it (None if absent)."""
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations)))


@lru_cache(maxsize=1)
def search_path_entries() -> tuple[str, ...]:
    """``file://<package>/conf`` of every installed plugin package that ships one, by name."""
    entries = []
    for _name, package in sorted(plugin_packages().items()):
        root = package_dir(package)
        if root is not None and (root / CONF_DIR).is_dir():
            entry = f"file://{(root / CONF_DIR).as_posix()}"
            if entry not in entries:
                entries.append(entry)
    return tuple(entries)
