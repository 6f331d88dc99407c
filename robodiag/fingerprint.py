"""Fingerprints identify a stage result: its plugin, code version, config and inputs."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import stat
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any


@lru_cache(maxsize=1)
def code_version() -> str:
    """robodiag's version plus a hash of the source of the core and of every plugin package.

    Any edit to the code of robodiag or of a plugin (committed or not, in a checkout or an
    installed wheel) changes it, so no result computed by other code is reused.
    """
    from importlib.metadata import entry_points

    from robodiag import __version__
    from robodiag.registry import ENTRY_POINT_GROUP

    packages = {"robodiag"} | {ep.value.split(".")[0].split(":")[0]
                               for ep in entry_points(group=ENTRY_POINT_GROUP)}
    digest = hashlib.sha256()
    for name in sorted(packages):
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            continue
        for root in spec.submodule_search_locations:
            for path in sorted(Path(root).rglob("*.py")):
                digest.update(str(path.relative_to(root)).encode())
                digest.update(path.read_bytes())
    return f"{__version__}+src{digest.hexdigest()[:12]}"


def fingerprint(plugin: str, config: Mapping[str, Any], inputs: Mapping[str, str]) -> str:
    """Hash of a stage plugin, the code version, its resolved config and its inputs'
    fingerprints."""
    payload = {
        "plugin": plugin,
        "code": code_version(),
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
