"""Range checks of component parameters, shared by the FPDE components' `fit`."""

from __future__ import annotations

import math

from robodiag.errors import ConfigError


def check_range(
    obj: object, keys: tuple[str, ...], where: str, low: float = 0.0, high: float | None = None
) -> None:
    """ConfigError naming the first attribute of `obj` among `keys` that is not a finite number
    in [low, high] (``>= low`` when `high` is None); `where` is the config node, e.g. ``bounds``.

    NaN fails every comparison, so the test is written as "inside the range", never as
    "outside it": ``nan < low`` is false and would let NaN through.
    """
    for key in keys:
        value = getattr(obj, key)
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        inside = number and math.isfinite(value) and low <= value and (
            high is None or value <= high)
        if not inside:
            span = f">= {low:g}" if high is None else f"in [{low:g}, {high:g}]"
            finite = "" if number and math.isfinite(value) else "a finite number "
            raise ConfigError(f"{where}.{key} must be {finite}{span}, got {value}")
