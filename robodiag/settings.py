"""One reader for a plugin's settings group: a config node onto its settings dataclass."""

from __future__ import annotations

from dataclasses import fields
from typing import Any, TypeVar

from robodiag.errors import ConfigError

T = TypeVar("T")


def read_settings(node: Any, schema: type[T], group: str) -> T:
    """`node` (a DictConfig, a mapping or None) as `schema`; ConfigError naming an unknown key
    of ``group`` and the allowed ones. Field values are checked by the caller or the schema."""
    from omegaconf import DictConfig, OmegaConf

    if node is None:
        return schema()
    values = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    if not isinstance(values, dict):
        raise ConfigError(f"{group}: expected a mapping of settings, got {values!r}")
    allowed = {f.name for f in fields(schema)}  # type: ignore[arg-type]
    for key in values:
        if key not in allowed:
            raise ConfigError(f"unknown key '{group}.{key}'; allowed: "
                              f"{', '.join(sorted(allowed))}")
    return schema(**values)
