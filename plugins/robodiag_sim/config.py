"""Config nodes as plain Python containers (the sim plugin's one OmegaConf conversion)."""

from __future__ import annotations

from typing import Any


def plain(node: Any) -> Any:
    """`node` with OmegaConf containers (at any depth) resolved to dicts and lists."""
    from omegaconf import DictConfig, ListConfig, OmegaConf

    if isinstance(node, (DictConfig, ListConfig)):
        return OmegaConf.to_container(node, resolve=True)
    return node
