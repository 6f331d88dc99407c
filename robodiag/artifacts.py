"""Artifact files: Recordings and bundles, written atomically and read without pickles.

A *bundle* is a dict whose leaves are numpy arrays or JSON values. It is stored as one NPZ: the
arrays under their '/'-joined key paths and the JSON part under ``__json__``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from robodiag import npzfile
from robodiag.atomic import atomic_path
from robodiag.errors import DataError
from robodiag.recording import Recording

BUNDLE_VERSION = 1
RECORDING_TYPE = "recording"


def suffix(type_name: str) -> str:
    return ".rec.npz" if type_name == RECORDING_TYPE else ".npz"


def check_type(name: str, type_name: str, value: Any, stage: str) -> None:
    """Raise if `value` cannot be stored as artifact `name` of type `type_name`."""
    if type_name == RECORDING_TYPE:
        if not isinstance(value, Recording):
            raise TypeError(
                f"stage '{stage}' made artifact '{name}' as {type(value).__name__}, "
                "declared type is recording"
            )
    elif not isinstance(value, dict):
        raise TypeError(
            f"stage '{stage}' made artifact '{name}' as {type(value).__name__}; "
            f"bundle type '{type_name}' must be a dict"
        )


def _split(value: Any, prefix: str, arrays: dict[str, np.ndarray]) -> Any:
    """JSON part of `value`; arrays are moved to `arrays` and replaced by a reference."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "O":
            value = value.astype(str)
        arrays[prefix] = value
        return {"__array__": prefix}
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str) or "/" in key:
                raise TypeError(f"bundle key {key!r} at '{prefix}' must be a str without '/'")
            out[key] = _split(item, f"{prefix}/{key}" if prefix else key, arrays)
        return out
    if isinstance(value, (list, tuple)):
        return [_split(item, f"{prefix}/{i}", arrays) for i, item in enumerate(value)]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    raise TypeError(f"bundle value at '{prefix}' has unsupported type {type(value).__name__}")


def _join(value: Any, arrays: dict[str, np.ndarray]) -> Any:
    if isinstance(value, dict):
        if set(value) == {"__array__"}:
            return arrays[value["__array__"]]
        return {k: _join(v, arrays) for k, v in value.items()}
    if isinstance(value, list):
        return [_join(v, arrays) for v in value]
    return value


def save(value: Any, type_name: str, directory: Path, name: str) -> Path:
    """Write artifact `name` of `type_name` into `directory` with its content digest (see
    `robodiag.npzfile`); return its path."""
    path = directory / f"{name}{suffix(type_name)}"
    if type_name == RECORDING_TYPE:
        return value.save(path)
    arrays: dict[str, np.ndarray] = {}
    body = _split(value, "", arrays)
    header = {"bundle_version": BUNDLE_VERSION, "type": type_name, "body": body}
    arrays["__json__"] = np.array(json.dumps(header))
    return npzfile.write(path, arrays)


def load(path: Path, type_name: str, expected: str | None = None) -> Any:
    """Read an artifact written by `save`, verified before it is trusted.

    The file must carry its stored digest and match it (arrays changed or swapped after the
    write are refused), have the declared type, and, when `expected` is given, have that
    `digest` (the one recorded when it was computed: a valid artifact of another run put in
    its place is refused). Any failure is a DataError naming the file.
    """
    path = Path(path)
    if type_name == RECORDING_TYPE:
        value = Recording.load(path, verify=True)
    else:
        arrays = npzfile.read(path, "artifact", f"a '{type_name}' artifact", True)
        try:
            header = json.loads(str(arrays.pop("__json__")))
        except (KeyError, ValueError) as exc:
            raise DataError(f"artifact '{path}' has no valid header ({exc}); rerun with "
                            "force=true") from None
        if not isinstance(header, dict) or "body" not in header:
            raise DataError(f"artifact '{path}' has no valid header; rerun with force=true")
        if header.get("type") != type_name:
            raise DataError(
                f"artifact '{path}' is a '{header.get('type')}', expected '{type_name}'"
            )
        try:
            value = _join(header["body"], arrays)
        except (KeyError, TypeError) as exc:
            raise DataError(f"artifact '{path}' refers to a missing array ({exc}); rerun with "
                            "force=true") from None
    found = digest(value, type_name) if expected is not None else None
    if found != expected:
        raise DataError(f"artifact '{path}' is not the one its run computed (digest {found}, "
                        f"recorded {expected}); rerun with force=true")
    return value


def digest(value: Any, type_name: str) -> str:
    """Content hash of an artifact: equal content gives an equal digest, however it was made.

    Downstream fingerprints use it, so a stage whose inputs did not change is reused even when
    the config of the stage that made them did (e.g. the same normal reference cycles under
    another fault scenario).
    """
    h = hashlib.sha256(type_name.encode())
    if isinstance(value, Recording):
        rec = value
        header = {
            "channels": [c.to_dict() for c in rec.channels],
            "sample_time": rec.sample_time,
            "truth_components": list(rec.truth_components),
            "meta": rec.meta,
        }
        h.update(json.dumps(header, sort_keys=True, default=str).encode())
        arrays = {"data": rec.data, **{f"label__{k}": np.asarray(v) for k, v in
                                        sorted(rec.labels.items())}}
        if rec.truth is not None:
            arrays["truth"] = rec.truth
    else:
        arrays = {}
        body = _split(value, "", arrays)
        h.update(json.dumps(body, sort_keys=True).encode())
    for key in sorted(arrays):
        arr = np.ascontiguousarray(arrays[key])
        if arr.dtype.kind == "O":
            arr = arr.astype(str)
        h.update(f"{key}|{arr.dtype.str}|{arr.shape}".encode())
        h.update(arr.tobytes())
    return h.hexdigest()[:20]


def write_file(directory: Path, filename: str, value: Any) -> Path:
    """Write a stage's report file atomically: Figure -> PNG, str, bytes, or JSON-able."""
    path = directory / filename
    with atomic_path(path) as tmp:
        if hasattr(value, "savefig"):
            value.savefig(tmp, format=path.suffix.lstrip(".") or "png", dpi=110)
            import matplotlib.pyplot as plt

            plt.close(value)
        elif isinstance(value, bytes):
            tmp.write_bytes(value)
        elif isinstance(value, str):
            tmp.write_text(value)
        else:
            tmp.write_text(json.dumps(value, indent=2, default=json_default))
    return path


def json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")
