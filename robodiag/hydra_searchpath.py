"""The Hydra SearchPathPlugin that puts each installed plugin's config dir on the search path.

`register()` hands it to Hydra's plugin registry (``Plugins.instance().register``), which
``@hydra.main`` and the compose API both consult when they build the search path; robodiag's
`register_configs()` calls it. (A module under the ``hydra_plugins`` namespace package would be
found by scanning instead, but not from an editable install, whose namespace path cannot be
walked.)
"""

from __future__ import annotations

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

from robodiag.searchpath import search_path_entries

PROVIDER = "robodiag-plugin"


class RobodiagSearchPathPlugin(SearchPathPlugin):
    """Appends `robodiag.searchpath.search_path_entries()` (one per plugin that ships conf/)."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        for entry in search_path_entries():
            search_path.append(provider=PROVIDER, path=entry)


def register() -> None:
    """Register the plugin with Hydra (idempotent)."""
    from hydra.core.plugins import Plugins

    Plugins.instance().register(RobodiagSearchPathPlugin)
