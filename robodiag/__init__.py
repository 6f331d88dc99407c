"""robodiag: config-driven robot fault detection, diagnosis and health evaluation."""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"


def run(overrides: list[str]) -> dict[str, Any]:
    """Run robodiag as the CLI would with `overrides`; return the summary dict (summary.json)."""
    from robodiag.app import run_overrides

    return run_overrides(overrides)
