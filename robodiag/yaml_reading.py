"""Config files read by libyaml's parser, with OmegaConf's own loading rules.

``OmegaConf.load`` (every config file Hydra composes, and robodiag's own) reads YAML with
PyYAML's pure-Python parser, and builds a new loader class for every file. The loader
:func:`libyaml_loader` gives is PyYAML's C parser in front of OmegaConf's own loader class:
its resolvers (its float forms, no timestamps), constructors and refusal of a duplicate key.
It reads the project's configs into the same containers, without a Python parser
(tests/test_yaml_reading.py compares both loaders on every YAML file of the project and on
edge cases). Two differences are known, both in text no config needs: a tab right after a
key's colon is refused by the Python parser and read by libyaml, a lone surrogate escape
(``"\\ud800"``) the other way round; the gate judges what was read either way. Without
PyYAML's C extension nothing changes.
"""

from __future__ import annotations

from functools import cache
from typing import Any


@cache
def libyaml_loader() -> Any:
    """OmegaConf's YAML loader on libyaml's parser; None without PyYAML's C extension."""
    import yaml
    from omegaconf._utils import get_yaml_loader

    if not getattr(yaml, "__with_libyaml__", False):
        return None
    rules = get_yaml_loader()  # its constructors, resolvers and duplicate-key refusal

    from yaml.cyaml import CParser

    class OmegaConfCLoader(CParser, rules):  # type: ignore[misc, valid-type]
        """OmegaConf's loader with libyaml's parser and composer in front of its own."""

        def __init__(self, stream: Any) -> None:
            CParser.__init__(self, stream)
            yaml.constructor.SafeConstructor.__init__(self)
            yaml.resolver.Resolver.__init__(self)

    return OmegaConfCLoader


def read_configs_with_libyaml() -> None:
    """From now on in this process, ``OmegaConf.load`` and ``OmegaConf.create`` of YAML text
    read with :func:`libyaml_loader`: the same containers, without a Python parser and a new
    loader class per file (set once, for every thread; nothing to restore). The command
    line's tuning (robodiag.command_tuning) applies it."""
    from omegaconf import _utils

    loader = libyaml_loader()
    if loader is None or hasattr(_utils.get_yaml_loader, "__wrapped__"):
        return

    def get_yaml_loader() -> Any:
        return loader

    get_yaml_loader.__wrapped__ = _utils.get_yaml_loader  # type: ignore[attr-defined]
    _utils.get_yaml_loader = get_yaml_loader


def omegaconf_loader() -> Any:
    """OmegaConf's own loader (pure Python), whether or not libyaml reads the configs."""
    from omegaconf import _utils

    return getattr(_utils.get_yaml_loader, "__wrapped__", _utils.get_yaml_loader)()
