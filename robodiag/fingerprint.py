"""Fingerprints identify a stage result: its plugin, code version, config and inputs."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any


@lru_cache(maxsize=1)
def code_version() -> str:
    """robodiag's version, plus the git commit of a source checkout when there is one."""
    from robodiag import __version__

    git = Path(__file__).resolve().parent.parent / ".git"
    try:
        head = (git / "HEAD").read_text().strip()
        if head.startswith("ref: "):
            ref = head[5:]
            ref_file = git / ref
            if ref_file.is_file():
                head = ref_file.read_text().strip()
            else:
                packed = (git / "packed-refs").read_text().splitlines()
                head = next(line.split()[0] for line in packed if line.endswith(" " + ref))
        return f"{__version__}+g{head[:12]}"
    except (OSError, StopIteration):
        return __version__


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
    """SHA-256 of a file's content ('missing' if it does not exist: the stage reports that)."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
    except OSError:
        return "missing"
    return digest.hexdigest()
