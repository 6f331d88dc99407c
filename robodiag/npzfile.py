"""NPZ files robodiag writes and reads: checked before any byte is trusted, digest-verified.

Reading an NPZ checks, in this order and before allocating anything: that the path is a
regular file (a FIFO or ``/dev/zero`` would block or never end), that it is not empty, that it
is a zip archive (a text file is "not an NPZ", not "pickled data"), and that every member's
``.npy`` header is a plain dtype whose claimed size fits in the bytes the archive stores for it
(a forged header claiming 138 TiB is refused, not allocated). Writing stores a SHA-256 of every
array (name, dtype, shape, bytes) as the member ``__digest__``; reading recomputes it, so two
swapped arrays, or any change that keeps the file valid, are refused with the file's name.
"""

from __future__ import annotations

import hashlib
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from robodiag import filecheck
from robodiag.atomic import atomic_path
from robodiag.errors import DataError

DIGEST_KEY = "__digest__"


def content_digest(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 of arrays by name: names, dtypes, shapes and bytes (the digest key excluded)."""
    h = hashlib.sha256()
    for key in sorted(k for k in arrays if k != DIGEST_KEY):
        arr = np.ascontiguousarray(arrays[key])
        h.update(f"{key}|{arr.dtype.str}|{arr.shape}|".encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def write(path: Path, arrays: Mapping[str, np.ndarray]) -> Path:
    """Write `arrays` to `path` atomically, with their content digest."""
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    arrays[DIGEST_KEY] = np.array(content_digest(arrays))
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)  # type: ignore[arg-type]  # numpy: a name could be allow_pickle
    return path


def check_regular_file(path: Path, what: str, max_bytes: float | None = None) -> int:
    """Size in bytes of `path`; DataError unless it is an existing, non-empty regular file
    (``robodiag.filecheck``), not above `max_bytes`."""
    return filecheck.check_regular_file(path, what, max_bytes)


def _npy_header(fh: Any) -> tuple[tuple[int, ...], np.dtype, int]:
    """(shape, dtype, header length) of the .npy stream `fh`, reading only its header."""
    fmt = np.lib.format
    version = fmt.read_magic(fh)
    if version == (1, 0):
        shape, _, dtype = fmt.read_array_header_1_0(fh)
    elif version in ((2, 0), (3, 0)):
        shape, _, dtype = fmt.read_array_header_2_0(fh)
    else:
        raise ValueError(f"unsupported .npy format version {version}")
    return tuple(shape), dtype, fh.tell()


def _check_members(path: Path, what: str, kind: str) -> None:
    """Every member is a .npy whose header claims no more than the archive holds for it."""
    try:
        with zipfile.ZipFile(path) as zf:
            for info in zf.infolist():
                name = info.filename.removesuffix(".npy")
                with zf.open(info) as fh:
                    shape, dtype, header_end = _npy_header(fh)
                if dtype.hasobject:
                    raise DataError(f"{what} '{path}': array {filecheck.token(name)} holds "
                                    "Python objects (pickles are never loaded); re-save it with "
                                    "plain arrays")
                claimed = int(np.prod(shape, dtype=object)) * dtype.itemsize
                if claimed > info.file_size - header_end:
                    stored = filecheck.human_size(info.file_size - header_end)
                    raise DataError(
                        f"{what} '{path}': array {filecheck.token(name)} claims "
                        f"{filecheck.human_size(claimed)} (shape {tuple(shape)}, {dtype}) but "
                        f"the file stores {stored} for it; the file is damaged or forged"
                    )
    except DataError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, NotImplementedError) as exc:
        raise DataError(f"{what} '{path}' is not {kind} (unreadable member: "
                        f"{filecheck.library_reason(exc)})") from None


def read(path: Path, what: str, kind: str, require_digest: bool,
         max_bytes: float | None = None) -> dict[str, np.ndarray]:
    """All arrays of the NPZ at `path`, after the checks above; `what` names the file's role
    (``recording file``, ``artifact``) and `kind` what it should be (``an NPZ Recording``).

    With `require_digest`, a file without a stored digest is refused too (a cache entry that
    cannot be verified is not reused).
    """
    path = Path(path)
    check_regular_file(path, what, max_bytes)
    if not zipfile.is_zipfile(path):
        raise DataError(f"{what} '{path}' is not {kind} (not an NPZ/zip archive); give a file "
                        "written by robodiag")
    _check_members(path, what, kind)
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise DataError(f"{what} '{path}' is corrupt ({filecheck.library_reason(exc)}); "
                        "re-save or recompute it") from None
    stored = arrays.pop(DIGEST_KEY, None)
    if stored is None:
        if require_digest:
            raise DataError(f"{what} '{path}' has no stored digest, so it cannot be verified; "
                            "recompute it (force=true)")
        return arrays
    if str(stored) != content_digest(arrays):
        raise DataError(f"{what} '{path}' does not match its stored digest (its arrays were "
                        "changed or swapped after it was written); recompute or re-save it")
    return arrays
