"""Fingerprints identify a stage result: its plugin, its code version, config and inputs."""

from __future__ import annotations

import hashlib
import json
import os
import stat
from collections.abc import Mapping
from functools import cache
from typing import Any


def _source_digest(package: str) -> str:
    """Hash of the file names and contents of a package's Python source ('' if not found)."""
    from robodiag.searchpath import package_dir

    root = package_dir(package)
    if root is None:
        return ""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


@cache
def code_version(package: str | None = None) -> str:
    """robodiag's version plus a hash of the core's source, and of `package`'s if given.

    A stage's results depend on the core and on its own plugin package only: editing or
    installing another plugin changes no fingerprint of this one's. Any edit to those
    sources (committed or not, in a checkout or an installed wheel) changes it.
    """
    if package and package != "robodiag":  # the core's part read once for every package
        return f"{code_version()}+{package}.{_source_digest(package)}"
    from robodiag import __version__

    return f"{__version__}+src{_source_digest('robodiag')}"


def stage_package(plugin: str) -> str:
    """The top-level package of the module that defines stage `plugin`."""
    from robodiag.registry import get_stage

    return get_stage(plugin).fn.__module__.split(".")[0]


def fingerprint(plugin: str, config: Mapping[str, Any], inputs: Mapping[str, str]) -> str:
    """Hash of a stage plugin, its code version (core + its own package), its resolved config
    and its inputs' fingerprints."""
    payload = {
        "plugin": plugin,
        "code": code_version(stage_package(plugin)),
        "config": config,
        "inputs": dict(sorted(inputs.items())),
    }
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def file_digest(path: str) -> str:
    """SHA-256 of a file's content ('missing' if it does not exist or is no regular file: the
    stage reports that; a FIFO or /dev/zero is never read, it would block or never end)."""
    digest = hashlib.sha256()
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return "missing"
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
    except OSError:
        return "missing"
    return digest.hexdigest()
