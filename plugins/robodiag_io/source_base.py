"""What every io source shares: the channel map, the timing settings, labels and classes."""

from __future__ import annotations

import glob
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from robodiag import filecheck
from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag_io import sanity as data_sanity
from robodiag_io.assemble import DUPLICATES, GAP_FACTOR, Report, Table, Timing, assemble
from robodiag_io.channel_map import MappedChannel, check_stand_ins, parse_channels
from robodiag_io.segment import CycleSettings, cut


class Source(Protocol):
    """A registered `source`: reads real logs into one Recording (one cycle per run)."""

    def read(self) -> tuple[Recording, Report]:
        """The Recording and the report of its time stamps; DataError on bad data."""
        ...

    def files(self) -> list[str]:
        """The files it reads (their content joins the stage fingerprint)."""
        ...


class MappedSource:
    """Base of the sources: checks the map and timing settings in the constructor (no I/O).

    Every source also takes ``sanity`` (the data checks of `robodiag_io.sanity`, each named
    in its message with the setting that turns it off) and ``max_file_mb`` (the largest file
    it opens).
    """

    where = "data"
    source_key = "column"
    #: The unit the source's time column is read in (None: fixed by the format).
    time_unit: str | None = None

    def __init__(
        self,
        channels: list,
        sample_time: float | None = None,
        samples: int | None = None,
        duplicates: str = DUPLICATES,
        gap_factor: float = GAP_FACTOR,
        max_gap: float | None = None,
        classes: dict | None = None,
        normal: list | None = None,
        recordings: str | list = "others",
        sanity: dict | None = None,
        max_file_mb: float = filecheck.LIMITS.max_file_mb,
        cycles: dict | None = None,
        stand_ins: dict | None = None,
    ) -> None:
        self.channels = channels
        self.stand_ins = stand_ins  # {tau_fb: current, q_cmd: reference}
        self.cycles = cycles  # cut continuous runs into cycles (robodiag_io.segment)
        self.cycles_ = CycleSettings.parse(cycles, f"{self.where}.cycles")
        # which runs io.acquire hands to detect: 'others' (not normal), 'all', or [classes]
        self.recordings = recordings
        self.sample_time = sample_time
        self.samples = samples
        self.duplicates = duplicates
        self.gap_factor = gap_factor
        self.max_gap = max_gap
        self.classes = classes
        self.normal = normal
        self.mapped_: list[MappedChannel] = parse_channels(channels, self.where, self.source_key,
                                                           stand_ins)
        self.stand_ins_ = check_stand_ins(stand_ins, self.where)
        self.timing_ = Timing.checked(
            self.where, sample_time=sample_time, samples=samples, duplicates=duplicates,
            gap_factor=gap_factor, max_gap=max_gap,
        )
        if classes is not None and not isinstance(classes, Mapping):
            raise ConfigError(f"{self.where}.classes must map label values to class names")
        if normal is not None and (isinstance(normal, str) or not isinstance(normal, Sequence)):
            raise ConfigError(f"{self.where}.normal must be a list of class names")
        self.normal_ = tuple(str(n) for n in (normal if normal is not None else ["normal"]))
        self.sanity = sanity
        self.sanity_ = data_sanity.Sanity.checked(sanity, self.where)
        self.max_file_mb = max_file_mb
        if isinstance(max_file_mb, bool) or not isinstance(max_file_mb, (int, float)) or \
                not 0 < max_file_mb < float("inf"):
            raise ConfigError(f"{self.where}.max_file_mb must be a positive number of MiB, got "
                              f"{max_file_mb!r}")
        self.limits_ = filecheck.FileLimits(max_file_mb=float(max_file_mb))
        #: {1-based joint: (low, high) rad} of the robot the data is for (set by the stage);
        #: None: a data-only robot, angles are bounded by ``sanity.max_turns``.
        self.joint_limits_: Mapping[int, tuple[float, float]] | None = None

    def assemble(self, table: Table, meta: Mapping[str, Any],
                 cut_line: int | None = None) -> tuple[Recording, Report]:
        """The Recording of `table`, after the data sanity checks (`robodiag_io.sanity`), cut
        into cycles where the map has a ``cycles`` section (`robodiag_io.segment`)."""
        data_sanity.check(table, self.mapped_, self.sanity_, self.timing_,
                          self.time_unit, self.joint_limits_, cut_line)
        if self.cycles_ is None:
            return assemble(table, self.mapped_, self.timing_, self.classes, self.normal_, meta)
        table, cycles = cut(table, self.mapped_, self.cycles_, self.timing_.sample_time)
        rec, report = assemble(table, self.mapped_, self.timing_, self.classes, self.normal_,
                               meta)
        report.cycles = cycles
        rec.labels["cycle_s"] = cycles.lengths * (report.median_step or report.sample_time)
        rec.labels["start_s"] = np.asarray(cycles.starts_s, dtype=np.float64)
        rec.labels["run"] = cycles.names.astype(str)  # "<run or file> <label>#<k>"
        rec.meta["time_report"] = report.summary()
        return rec, report

    def checked_file(self, path: str, what: str) -> Path:
        """`path` as a Path after the file checks (regular, not empty, within max_file_mb)."""
        filecheck.check_regular_file(path, what, self.limits_.max_file_mb * 2**20)
        return Path(path)


def expand_paths(path: Any, what: str) -> list[str]:
    """The files of ``path``: one path, a glob pattern, or a list of them (globs sorted)."""
    items = [path] if isinstance(path, (str, Path)) else list(path or [])
    if not items:
        raise ConfigError(f"data.path: give a {what}, a glob pattern or a list of them")
    out: list[str] = []
    for item in items:
        text = str(item)
        if any(ch in text for ch in "*?["):
            found = sorted(glob.glob(text))
            if not found:
                raise DataError(f"data.path pattern '{text}' matches no {what}; check it "
                                "(relative paths are from the current directory)")
            out += found
        else:
            out.append(text)
    return out


def check_column_names(columns: Any) -> None:
    """ConfigError unless ``columns`` is a list of distinct names (a headerless CSV's)."""
    if isinstance(columns, str) or not isinstance(columns, Sequence) or not columns:
        raise ConfigError("data.columns must be the list of the CSV's column names, in order")
    seen: dict[str, int] = {}
    for i, c in enumerate(columns):
        if str(c) in seen:
            raise ConfigError(f"data.columns names column '{c}' twice (positions {seen[str(c)]} "
                              f"and {i}); give each column its own name")
        seen[str(c)] = i


def join_tables(tables: Sequence[Table], labels: Sequence[str] | None, what: str) -> Table:
    """One Table of several files: a file is a run (or its runs are), ``labels`` one per file."""
    if labels is not None and len(labels) != len(tables):
        raise ConfigError(f"data.labels has {len(labels)} classes for {len(tables)} {what}s; "
                          "give one per file")
    if len(tables) == 1 and labels is None:
        return tables[0]
    sizes = [t.values.shape[0] for t in tables]
    file_of_row = np.repeat(np.arange(len(tables)), sizes)
    wheres = np.asarray([t.where for t in tables])
    first = tables[0]
    if len(tables) == 1:
        run = first.run
    elif first.run is None:
        run = wheres[file_of_row]
    else:
        run = np.char.add(np.char.add(wheres[file_of_row], ":"),
                          np.concatenate([np.asarray(t.run).astype(str) for t in tables]))
    if labels is not None:
        label = np.asarray([str(x) for x in labels])[file_of_row]
    elif first.label is not None:
        label = np.concatenate([np.asarray(t.label) for t in tables])
    else:
        label = None
    time = None if first.time is None else np.concatenate([t.time for t in tables])
    extra = {k: np.concatenate([t.extra[k] for t in tables]) for k in first.extra}
    return Table(
        where=first.where if len(tables) == 1 else f"{len(tables)} {what}s ({first.where}, ...)",
        values=np.concatenate([t.values for t in tables]), run=run, time=time, label=label,
        rows=np.concatenate([t.rows if t.rows is not None else np.arange(n)
                             for t, n in zip(tables, sizes, strict=True)]),
        names={**first.names, "run": first.names.get("run", "file")}, extra=extra,
    )
