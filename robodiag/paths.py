"""Where the shipped config and pipeline directories are, in a checkout or an installed wheel."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _shipped(name: str) -> Path:
    """`name` inside the installed package (wheel), else beside it (source checkout, editable)."""
    for candidate in (_PACKAGE / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"robodiag's '{name}' directory is missing; reinstall robodiag")


def conf_dir() -> Path:
    """The directory of robodiag's Hydra config groups."""
    return _shipped("conf")


def pipelines_dir() -> Path:
    """The directory of robodiag's pipeline YAML files."""
    return _shipped("pipelines")
