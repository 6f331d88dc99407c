"""Atomic file writes: write to a temporary name in the same folder, then rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from robodiag.errors import ConfigError


def _umask() -> int:
    """The process umask (reading it means setting it; restored at once)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def not_writable(path: Path, exc: OSError) -> ConfigError:
    """The one-line error for a file or folder robodiag cannot write, naming the real path."""
    where = Path(exc.filename) if exc.filename else path
    reason = exc.strerror or type(exc).__name__
    return ConfigError(f"cannot write '{where}' ({reason}); make that place writable or choose "
                       "another one")


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside `path`; on success rename it to `path`, else remove it.

    A reader never sees a half-written file under `path`. The file gets the mode a plain
    ``open(path, "w")`` would give (0666 minus the umask), not mkstemp's private 0600, so other
    users of a shared store can read it. A folder that cannot be written is a ConfigError naming
    it (not an OSError blamed on another setting).
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise not_writable(path, exc) from None
    try:
        os.fchmod(fd, 0o666 & ~_umask())
    finally:
        os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text(path: Path, text: str) -> Path:
    """Write `text` to `path` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path
