"""Checks every reader of a user's file makes before it reads a byte, and safe error wording.

A path must be an existing regular file (a FIFO blocks, ``/dev/zero`` never ends, a folder is
no file), not empty and not larger than a size limit (a 2 GB sparse file is refused by its
size, not read). Text is read with a bounded line length. Messages never print a file's
content: :func:`token` quotes a short value only when it is plainly a name or a number, and
:func:`library_reason` drops the quoted text a library puts into its error messages.
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robodiag.errors import DataError


@dataclass(frozen=True)
class FileLimits:
    """Limits of a data file (the single source of their defaults)."""

    #: Largest file a reader opens, in MiB (``data.max_file_mb``).
    max_file_mb: float = 1024.0
    #: Longest line of a text file, in bytes.
    max_line_bytes: int = 1 << 20


LIMITS = FileLimits()

#: A value quoted in a message: a name or number of at most this many characters.
_TOKEN = re.compile(r"[A-Za-z0-9_.+\-]{1,24}")
_QUOTED = re.compile(r"'[^']*'|\"[^\"]*\"|`[^`]*`")


def human_size(size: float) -> str:
    """`size` bytes as ``1.5 GiB``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if size < 1024 or unit == "PiB":
            return f"{size:.3g} {unit}"
        size /= 1024
    return f"{size:.3g} B"


def check_regular_file(path: Path | str, what: str, max_bytes: float | None = None,
                       limit_name: str = "data.max_file_mb", allow_empty: bool = False) -> int:
    """Size in bytes of `path`; DataError unless it is an existing regular file, not empty
    (unless `allow_empty`) and not above `max_bytes` (`limit_name` is the setting to raise)."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise DataError(f"{what} '{path}' does not exist; check the path (relative paths are "
                        "from the current directory)") from None
    except OSError as exc:
        raise DataError(f"{what} '{path}' cannot be read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a folder" if stat.S_ISDIR(info.st_mode) else "a device, FIFO or socket"
        raise DataError(f"{what} '{path}' is not a regular file ({kind}); give the path of a "
                        "file")
    if info.st_size == 0 and not allow_empty:
        raise DataError(f"{what} '{path}' is empty (0 bytes); re-save or re-acquire it")
    if max_bytes is not None and info.st_size > max_bytes:
        raise DataError(f"{what} '{path}' is {human_size(info.st_size)}, above the limit of "
                        f"{human_size(max_bytes)} ({limit_name}); raise {limit_name} or split "
                        "the file")
    if not os.access(path, os.R_OK):
        raise DataError(f"{what} '{path}' cannot be read (permission denied)")
    return info.st_size


def token(value: object) -> str:
    """`value` quoted if it is a short name or number; else only its length is told."""
    text = str(value)
    if _TOKEN.fullmatch(text.strip()):
        return repr(text.strip())
    return f"a {len(text)}-character value"


def library_reason(exc: BaseException, limit: int = 120) -> str:
    """A library's error as one short line, without the file text it may quote."""
    text = " ".join(str(exc).split())
    text = _QUOTED.sub("'…'", text)
    text = re.sub(r"(got \d+ columns?)\s*:.*", r"\1", text)  # pyarrow: "..., got 1: <row>"
    text = re.sub(r"(invalid value)\s*.*", r"\1", text)
    return text[:limit] or type(exc).__name__


def longest_line(raw: bytes) -> tuple[int, int]:
    """(length in bytes, 1-based line number) of the longest line of `raw` (vectorised)."""
    ends = np.flatnonzero(np.frombuffer(raw, dtype=np.uint8) == 10)
    bounds = np.concatenate([[-1], ends, [len(raw)]])
    lengths = np.diff(bounds) - 1
    k = int(np.argmax(lengths))
    return int(lengths[k]), k + 1


def read_bytes(path: Path | str, what: str, limits: FileLimits = LIMITS,
               limit_name: str = "data.max_file_mb") -> bytes:
    """The bytes of a text file after the checks above; DataError on a line that is too long."""
    size = check_regular_file(path, what, limits.max_file_mb * 2**20, limit_name)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(size)  # read(n) allocates n bytes first: the size, not the limit
    except OSError as exc:
        raise DataError(f"{what} '{path}' cannot be read ({exc.strerror or exc})") from None
    length, line = longest_line(raw)
    if length > limits.max_line_bytes:
        raise DataError(f"{what} '{path}' line {line} is {human_size(length)} long, above "
                        f"{human_size(limits.max_line_bytes)}; it is not a text table of this "
                        "kind")
    return raw
