"""Range checks of component parameters, shared by the FPDE components' `fit`."""

from __future__ import annotations

from robodiag.errors import ConfigError


def check_range(
    obj: object, keys: tuple[str, ...], where: str, low: float = 0.0, high: float | None = None
) -> None:
    """ConfigError naming the first attribute of `obj` among `keys` outside [low, high]
    (``>= low`` when `high` is None); `where` is the config node, e.g. ``bounds``."""
    for key in keys:
        value = getattr(obj, key)
        if value < low or (high is not None and value > high):
            span = f">= {low:g}" if high is None else f"in [{low:g}, {high:g}]"
            raise ConfigError(f"{where}.{key} must be {span}, got {value}")
