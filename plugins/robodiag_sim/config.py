"""Config nodes as plain Python containers (the sim plugin's one OmegaConf conversion)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from robodiag.errors import ConfigError


def plain(node: Any) -> Any:
    """`node` with OmegaConf containers (at any depth) resolved to dicts and lists."""
    from omegaconf import DictConfig, ListConfig, OmegaConf

    if isinstance(node, (DictConfig, ListConfig)):
        return OmegaConf.to_container(node, resolve=True)
    return node


def check_keys(node: Mapping[str, Any], allowed: Iterable[str], where: str) -> None:
    """ConfigError naming the keys of `node` (at `where`) that are not `allowed`."""
    allowed = sorted(allowed)
    unknown = set(node) - set(allowed)
    if unknown:
        raise ConfigError(
            f"unknown key(s) {sorted(unknown)} in {where}; allowed: {', '.join(allowed)}"
        )
