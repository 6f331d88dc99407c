"""Artifacts stored by content: one copy of identical bytes across runs.

A run's artifact folder holds hard links to blobs under ``<artifact root>/.robodiag-content``,
named by their content: an NPZ written by robodiag by the digest of its arrays that it already
carries (``__digest__``, computed when it was written: nothing is hashed again), any other file
by the SHA-256 of its bytes. The run dir's file becomes a link to the same blob, so a computed
artifact exists once on disk however many runs and run dirs name it. Where links are not
possible (another file system) a file is copied.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import zipfile
from pathlib import Path

import numpy as np

from robodiag.npzfile import DIGEST_KEY

CONTENT_DIR = ".robodiag-content"


def content_key(path: Path) -> str:
    """The name of `path`'s blob: ``npz-<array digest>`` or ``sha256-<byte digest>``."""
    if path.name.endswith(".npz"):
        try:
            with zipfile.ZipFile(path) as zf, zf.open(f"{DIGEST_KEY}.npy") as fh:
                stored = str(np.lib.format.read_array(fh, allow_pickle=False))
            if len(stored) == 64:
                return f"npz-{stored}"
        except (KeyError, OSError, ValueError, zipfile.BadZipFile):
            pass  # not one of robodiag's NPZ files: named by its bytes
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return f"sha256-{digest.hexdigest()}"


def _place(source: Path, target: Path) -> None:
    """`target` becomes a hard link to `source` (a copy where links fail), atomically."""
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.link")
    tmp.unlink(missing_ok=True)
    try:
        try:
            os.link(source, tmp)
        except OSError:
            shutil.copyfile(source, tmp)
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def store_file(path: Path, root: Path) -> Path:
    """The blob holding `path`'s content under `root` (made from `path` if new); `path`
    itself becomes a link to it where it can."""
    blob = root / CONTENT_DIR / content_key(path)
    if not blob.is_file():
        _place(path, blob)
    elif not os.path.samefile(path, blob):
        try:
            _place(blob, path)  # the run dir keeps a link, not a second copy
        except OSError:
            pass
    return blob


def log_directory(directory: Path, destination: Path, root: Path) -> None:
    """Every file under `directory` into `destination` (same relative paths), by content."""
    for path in sorted(directory.rglob("*")):
        if path.is_file() and not path.name.startswith("."):
            _place(store_file(path, root), destination / path.relative_to(directory))


def link_files(source: Path, destination: Path) -> None:
    """The files directly in `source` (a run's figures and reports, not its stored stage
    artifacts) linked into `destination`."""
    for path in sorted(source.iterdir()):
        if path.is_file() and not path.name.startswith("."):
            _place(path, destination / path.name)
