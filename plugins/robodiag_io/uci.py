"""Source ``uci``: the UCI "Robot Execution Failures" text format (LP1-LP5).

Each instance is a class line, then 15 lines of 6 integers ``Fx Fy Fz Tx Ty Tz`` (forces and
torques at regular intervals over 315 ms after a failure was detected, so 21 ms apart). One
instance becomes one cycle; its class is the cycle's condition. The five files are shipped in
``robodiag_io/data/uci`` (CC BY 4.0, see ATTRIBUTION.md there); ``problem: lp1`` picks one.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from robodiag import filecheck
from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.registry import component
from robodiag_io.assemble import Report, Table
from robodiag_io.source_base import MappedSource

COLUMNS = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")
ROWS_PER_INSTANCE = 15
PROBLEMS = ("lp1", "lp2", "lp3", "lp4", "lp5")


def shipped_file(problem: str) -> Path:
    """The shipped data file of a learning problem (lp1..lp5)."""
    if problem not in PROBLEMS:
        raise ConfigError(f"data.problem '{problem}' is not one of {', '.join(PROBLEMS)}")
    return Path(str(resources.files("robodiag_io") / "data" / "uci" / f"{problem}.data"))


def parse_uci(text: str, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(values (instances*15, 6), class per row, line number (1-based) per row) of a UCI file."""
    lines = np.array(text.splitlines(), dtype=str)
    stripped = np.char.strip(lines)
    used = np.flatnonzero(stripped != "")
    if used.size == 0:
        raise DataError(f"uci file '{where}' is empty (line 1); expected a class line, then "
                        f"{ROWS_PER_INSTANCE} lines of {' '.join(COLUMNS)}")
    first = np.char.lstrip(stripped[used], "+-")
    is_row = np.char.isdigit(np.array([s[:1] for s in first.tolist()], dtype=str))
    heads = used[~is_row]
    rows = used[is_row]
    if heads.size == 0 or (rows.size and rows[0] < heads[0]):
        line = int(rows[0]) + 1 if rows.size else 1
        raise DataError(f"uci file '{where}' line {line}: numbers before any class line; "
                        "each instance starts with its class")
    block = np.searchsorted(heads, rows) - 1
    counts = np.bincount(block, minlength=heads.size)
    wrong = np.flatnonzero(counts != ROWS_PER_INSTANCE)
    if wrong.size:
        k = int(wrong[0])
        raise DataError(
            f"uci file '{where}' line {int(heads[k]) + 1}: instance {k + 1} "
            f"({filecheck.token(stripped[heads[k]])}) has {int(counts[k])} rows of "
            f"{' '.join(COLUMNS)}, expected {ROWS_PER_INSTANCE}; the file is truncated or edited"
        )
    tokens = " ".join(stripped[rows].tolist()).split()
    if len(tokens) != rows.size * len(COLUMNS):
        widths = np.array([len(s.split()) for s in stripped[rows].tolist()])
        i = int(np.flatnonzero(widths != len(COLUMNS))[0])
        raise DataError(f"uci file '{where}' line {int(rows[i]) + 1}: {widths[i]} values, "
                        f"expected {len(COLUMNS)} ({' '.join(COLUMNS)})")
    try:
        values = np.array(tokens, dtype=np.float64).reshape(rows.size, len(COLUMNS))
    except ValueError:
        for i, s in enumerate(stripped[rows].tolist()):  # error path: find the line
            try:
                [float(v) for v in s.split()]
            except ValueError:
                bad = next(v for v in s.split() if not _is_number(v))
                raise DataError(f"uci file '{where}' line {int(rows[i]) + 1}: "
                                f"{filecheck.token(bad)} is not a number; expected "
                                f"{len(COLUMNS)} integers ({' '.join(COLUMNS)})") from None
        raise
    return values, stripped[heads][block], rows + 1


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


@component("source", "uci")
class UciSource(MappedSource):
    """UCI Robot Execution Failures file: one cycle of 15 x (Fx Fy Fz Tx Ty Tz) per instance.

    Args:
        channels: the channel map; ``column`` is one of Fx Fy Fz Tx Ty Tz.
        problem: lp1..lp5, a shipped file; or give `path`.
        path: a file in the same format (overrides `problem`).
        sample_time: 0.021 s (15 samples over 315 ms).
        classes: class-line value -> class name; None: as in the file.
        normal: the class names of normal instances (lp3 calls them ``ok``).
        sanity: the data checks (``robodiag_io.sanity``).
        max_file_mb: the largest file read (MiB).
    """

    def __init__(
        self, channels: list, problem: str | None = None, path: str | None = None,
        sample_time: float = 0.021, classes: dict | None = None, normal: list | None = None,
        recordings: str | list = "others", sanity: dict | None = None,
        max_file_mb: float = filecheck.LIMITS.max_file_mb,
    ) -> None:
        super().__init__(channels, sample_time=sample_time, classes=classes, normal=normal,
                         recordings=recordings, sanity=sanity, max_file_mb=max_file_mb)
        self.problem = problem
        self.path = path
        if path is None and problem is None:
            raise ConfigError("data: give data.problem (lp1..lp5) or data.path (a UCI file)")
        if path is None:
            shipped_file(str(problem))
        bad = [m.source for m in self.mapped_ if m.source not in COLUMNS]
        if bad:
            raise ConfigError(f"data.channels: column(s) {', '.join(bad)} are not UCI columns "
                              f"({' '.join(COLUMNS)})")

    def files(self) -> list[str]:
        return [str(self.path) if self.path else str(shipped_file(str(self.problem)))]

    def read(self) -> tuple[Recording, Report]:
        path = Path(self.files()[0])
        raw = filecheck.read_bytes(path, "uci file", self.limits_)
        try:
            text = raw.decode("ascii")
        except UnicodeDecodeError as exc:
            line = raw.count(b"\n", 0, exc.start) + 1
            raise DataError(f"uci file '{path}' line {line} holds a byte that is not ASCII "
                            f"(0x{raw[exc.start]:02x}); it is not a UCI text file") from None
        if "\x00" in text:
            line = raw.count(b"\n", 0, raw.index(b"\x00")) + 1
            raise DataError(f"uci file '{path}' line {line} holds NUL bytes; it is not a UCI "
                            "text file")
        values, classes, lines = parse_uci(text, str(path))
        block = np.repeat(np.arange(values.shape[0] // ROWS_PER_INSTANCE), ROWS_PER_INSTANCE)
        cols = [COLUMNS.index(m.source) for m in self.mapped_]
        factors = np.array([m.factor for m in self.mapped_])
        table = Table(
            where=str(path), values=values[:, cols] * factors, run=block, label=classes,
            rows=lines, names={"row": "line", "label": "class line", "run": "instance"},
        )
        meta = {"source_kind": "uci", "problem": self.problem or ""}
        return self.assemble(table, meta)
