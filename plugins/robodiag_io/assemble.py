"""From a long table (one row per time stamp) to a Recording (runs x samples x channels).

Every source reads its file into a `Table`: per-row values already in the Recording's units, a
run id, a time stamp and a label. `assemble` groups the rows by run (file order of first
appearance), sorts them by time, checks labels and time stamps, resamples irregular runs onto
a fixed sample time (linear interpolation, one vectorised pass over all runs), trims them to a
common length and reports gaps and duplicated time stamps. No Python loop over rows.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag_io.channel_map import MappedChannel

DUPLICATE_POLICIES = ("error", "first")
#: Defaults of every source's timing parameters (one place).
DUPLICATES = "error"
GAP_FACTOR = 1.5
#: A time step within this fraction of the sample time counts as regular (no resampling).
REGULAR_TOLERANCE = 1e-3


@dataclass
class Table:
    """Rows of one source, ready for assembly.

    Attributes:
        where: the file (or bag) the rows come from, for messages.
        values: (rows, channels) float64 in Recording units, channel order of the map.
        run: per-row run ids, or None (one run).
        time: per-row time in seconds, or None (rows are samples at the sample time).
        label: per-row label values, or None.
        rows: per-row position in the source (row of the file, message index of the topic).
        names: how messages name the source's parts: ``row``, ``time``, ``run``, ``label``
            (e.g. ``{"row": "message", "time": "header.stamp"}``).
    """

    where: str
    values: np.ndarray
    run: np.ndarray | None = None
    time: np.ndarray | None = None
    label: np.ndarray | None = None
    rows: np.ndarray | None = None
    names: dict[str, str] = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)  # per-row columns (cycle marks)

    def name(self, part: str) -> str:
        return self.names.get(part, part)


@dataclass(frozen=True)
class Timing:
    """How samples are formed from time stamps (the source's ``sample_time`` etc.)."""

    sample_time: float | None = None
    samples: int | None = None
    duplicates: str = DUPLICATES
    gap_factor: float = GAP_FACTOR
    max_gap: float | None = None

    @classmethod
    def checked(cls, where: str, **kwargs: Any) -> Timing:
        t = cls(**kwargs)
        if t.sample_time is not None and not t.sample_time > 0:
            raise ConfigError(f"{where}.sample_time must be > 0 s, got {t.sample_time}")
        if t.samples is not None and t.samples < 1:
            raise ConfigError(f"{where}.samples must be >= 1 or null, got {t.samples}")
        if t.duplicates not in DUPLICATE_POLICIES:
            raise ConfigError(
                f"{where}.duplicates: '{t.duplicates}' is not one of "
                f"{', '.join(DUPLICATE_POLICIES)}"
            )
        if not t.gap_factor > 1.0:
            raise ConfigError(f"{where}.gap_factor must be > 1, got {t.gap_factor}")
        if t.max_gap is not None and not t.max_gap > 0:
            raise ConfigError(f"{where}.max_gap must be > 0 s or null, got {t.max_gap}")
        return t


@dataclass
class Report:
    """What assembly did to the time stamps, for the stage summary and text."""

    rows: int
    runs: int
    samples: int
    sample_time: float
    resampled: bool
    gaps: int = 0
    largest_gap: float = 0.0
    gap_at: str = ""
    duplicates: int = 0
    trimmed: int = 0
    median_step: float | None = None
    cycles: Any = None  # the segmentation (robodiag_io.segment.Segmentation) of continuous runs

    def summary(self) -> dict[str, Any]:
        cut = {} if self.cycles is None else {"segmentation": self.cycles.summary()}
        return {
            **cut, "rows": self.rows, "runs": self.runs, "samples": self.samples,
            "sample_time": self.sample_time, "resampled": self.resampled, "gaps": self.gaps,
            "largest_gap_s": round(self.largest_gap, 9), "duplicated_timestamps": self.duplicates,
            "trimmed_samples": self.trimmed,
        }

    def text(self) -> str:
        parts = [] if self.cycles is None else [self.cycles.text()]
        parts += [
            f"{self.rows} rows -> {self.runs} runs x {self.samples} samples at "
            f"{self.sample_time * 1000:g} ms"
        ]
        if self.resampled:
            step = f" (median step {self.median_step * 1000:.4g} ms)" if self.median_step else ""
            parts.append(f"resampled by linear interpolation{step}")
        if self.gaps:
            parts.append(
                f"{self.gaps} gap(s) in the time stamps, largest {self.largest_gap * 1000:.4g} ms "
                f"({self.gap_at}), interpolated across"
            )
        else:
            parts.append("no gaps")
        if self.duplicates:
            parts.append(f"{self.duplicates} duplicated time stamp(s) dropped (first kept)")
        if self.trimmed:
            parts.append(f"{self.trimmed} samples trimmed to a common run length")
        return "; ".join(parts)


def check_finite(table: Table, channels: Sequence[MappedChannel]) -> None:
    """DataError naming the column and row of the first empty or non-finite value."""
    bad = ~np.isfinite(table.values)
    if not bad.any():
        return
    row, col = np.argwhere(bad)[0]
    where_row = int(table.rows[row]) if table.rows is not None else int(row)
    raise DataError(
        f"{table.where}: {channels[col].source!r} at {table.name('row')} {where_row} is empty "
        f"or not finite ({table.values[row, col]}); fill or drop that {table.name('row')}"
    )


def _runs(table: Table) -> tuple[np.ndarray, np.ndarray]:
    """(run ids in order of first appearance, per-row run index)."""
    n = table.values.shape[0]
    if table.run is None:
        return np.array(["0"]), np.zeros(n, dtype=np.int64)
    run = np.asarray(table.run)
    change = np.flatnonzero(run[1:] != run[:-1]) + 1
    ids = run[np.concatenate([[0], change])]
    if np.unique(ids).size == ids.size:  # each run in one block of rows: no sort needed
        inv = np.zeros(n, dtype=np.int64)
        inv[change] = 1
        return ids, np.cumsum(inv)
    uniq, first, inv = np.unique(run, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return uniq[order], rank[inv.ravel()]


def _row(table: Table, i: int) -> int:
    return int(table.rows[i]) if table.rows is not None else int(i)


def assemble(
    table: Table,
    channels: Sequence[MappedChannel],
    timing: Timing,
    classes: Mapping[Any, str] | None = None,
    normal: Sequence[str] = ("normal",),
    meta: Mapping[str, Any] | None = None,
) -> tuple[Recording, Report]:
    """The Recording of `table` and a report of its time stamps; DataError on bad rows."""
    where = table.where
    n_rows = table.values.shape[0]
    if n_rows == 0:
        raise DataError(f"{where}: no data rows; check the file and the map's run/label filter")
    check_finite(table, channels)
    run_ids, inv = _runs(table)
    rows = table.rows if table.rows is not None else np.arange(n_rows)
    if table.time is not None:
        if not np.isfinite(table.time).all():
            i = int(np.flatnonzero(~np.isfinite(table.time))[0])
            raise DataError(
                f"{where}: {table.name('time')!r} at {table.name('row')} {_row(table, i)} is "
                "empty or not finite; every row needs a time stamp"
            )
    grouped = bool((inv[1:] >= inv[:-1]).all())
    if table.time is not None:
        same = inv[1:] == inv[:-1]
        ordered = grouped and not (same & (np.diff(table.time) < 0)).any()
        order = None if ordered else np.lexsort((table.time, inv))
    else:
        order = None if grouped else np.argsort(inv, kind="stable")
    values, time, label = table.values, table.time, table.label
    if order is not None:  # rows out of (run, time) order: sort them
        values, inv, rows = values[order], inv[order], rows[order]
        time = None if time is None else np.asarray(time)[order]
        label = None if label is None else np.asarray(label)[order]
    time = None if time is None else np.asarray(time, dtype=np.float64)
    label = None if label is None else np.asarray(label)
    duplicates = 0
    if time is not None:
        same = inv[1:] == inv[:-1]
        dup = same & (np.diff(time) == 0.0)
        duplicates = int(dup.sum())
        if duplicates and timing.duplicates == "error":
            k = int(np.flatnonzero(dup)[0])
            raise DataError(
                f"{where}: duplicated time stamp {time[k]:.9g} s in run {run_ids[inv[k]]} "
                f"({table.name('time')!r} at {table.name('row')}s {rows[k]} and {rows[k + 1]}); "
                "drop the duplicates or set data.duplicates=first"
            )
        if duplicates:
            keep = np.ones(values.shape[0], dtype=bool)
            keep[1:][dup] = False
            values, inv, rows, time = values[keep], inv[keep], rows[keep], time[keep]
            label = None if label is None else label[keep]
    n_runs = run_ids.size
    counts = np.bincount(inv, minlength=n_runs)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    labels = _run_labels(table, label, inv, starts, rows, run_ids, classes, normal)
    if time is None:
        if timing.sample_time is None:
            raise ConfigError(f"{where}: no time column; give data.sample_time (s)")
        st, resampled, median, available = float(timing.sample_time), False, None, counts
        rel = None
    else:
        rel = time - time[starts][inv]
        same = inv[1:] == inv[:-1]
        steps = np.diff(rel)[same]
        median = float(np.median(steps)) if steps.size else None
        st = float(timing.sample_time or median or 0.0)
        if not st > 0:
            raise ConfigError(f"{where}: cannot infer the sample time (one row per run); give "
                              "data.sample_time")
        resampled = bool(steps.size) and bool(
            np.any(np.abs(steps - st) > REGULAR_TOLERANCE * st)
        )
        ends = rel[starts + counts - 1]
        available = counts if not resampled else np.floor(ends / st + 1e-6).astype(np.int64) + 1
    report = Report(rows=n_rows, runs=n_runs, samples=0, sample_time=st, resampled=resampled,
                    duplicates=duplicates, median_step=median)
    if rel is not None:
        _gaps(report, table, rel, inv, rows, run_ids, st, timing)
    samples = int(timing.samples or available.min())
    short = np.flatnonzero(available < samples)
    if short.size:
        r = int(short[0])
        raise DataError(
            f"{where}: run {run_ids[r]} has {int(available[r])} samples at {st:g} s "
            f"({table.name('row')}s {rows[starts[r]]}-{rows[starts[r] + counts[r] - 1]}), "
            f"{samples} wanted (data.samples); drop the run or lower data.samples"
        )
    report.samples = samples
    report.trimmed = int((available - samples).sum())
    if resampled:
        assert rel is not None  # resampled only with a time column
        data = _interpolate(values, rel, starts, counts, samples, st)
    else:
        index = starts[:, None] + np.arange(samples)[None, :]
        data = values[index]
    rec = Recording(
        data=np.ascontiguousarray(data, dtype=np.float64),
        channels=tuple(c.spec for c in channels),
        sample_time=st,
        labels=labels,
        meta={"source": where, **(meta or {}), "time_report": report.summary()},
    )
    return rec.validate(), report


def _gaps(report: Report, table: Table, rel: np.ndarray, inv: np.ndarray, rows: np.ndarray,
          run_ids: np.ndarray, st: float, timing: Timing) -> None:
    same = inv[1:] == inv[:-1]
    step = np.where(same, np.diff(rel), 0.0)
    gap = step > timing.gap_factor * st
    report.gaps = int(gap.sum())
    if not report.gaps:
        return
    k = int(np.argmax(step))
    report.largest_gap = float(step[k])
    report.gap_at = (f"run {run_ids[inv[k]]}, {rel[k]:.6g}-{rel[k + 1]:.6g} s, "
                     f"{table.name('row')}s {rows[k]}-{rows[k + 1]}")
    if timing.max_gap is not None and report.largest_gap > timing.max_gap:
        raise DataError(
            f"{table.where}: a gap of {report.largest_gap:.6g} s in {table.name('time')!r} "
            f"({report.gap_at}) exceeds data.max_gap={timing.max_gap:g} s; cut the run there "
            "or raise data.max_gap"
        )


def _interpolate(values: np.ndarray, rel: np.ndarray, starts: np.ndarray, counts: np.ndarray,
                 samples: int, st: float) -> np.ndarray:
    """Linear interpolation of every run onto ``k * st`` (k < samples), all runs at once.

    Rows are sorted by (run, time); one searchsorted on the key ``run * span + time`` finds
    each grid instant's left neighbour within its run.
    """
    n_runs = starts.size
    span = float(rel.max()) + 2.0 * st * samples + 1.0
    run_of_row = np.repeat(np.arange(n_runs), counts)
    key = run_of_row * span + rel
    grid = np.arange(samples) * st
    grid_key = (np.arange(n_runs)[:, None] * span + grid[None, :]).ravel()
    pos = np.searchsorted(key, grid_key, side="right") - 1
    lo = np.repeat(starts, samples)
    hi = np.repeat(starts + counts - 1, samples)
    left = np.clip(pos, lo, np.maximum(hi - 1, lo))
    right = np.minimum(left + 1, hi)
    t = np.tile(grid, n_runs)
    den = rel[right] - rel[left]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(den > 0, (t - rel[left]) / den, 0.0)
    w = np.clip(w, 0.0, 1.0)
    out = np.empty((left.size, values.shape[1]))
    for k in range(values.shape[1]):  # per channel: 1-D gathers on contiguous columns
        col = np.ascontiguousarray(values[:, k])
        a = col[left]
        step = col[right]
        step -= a
        step *= w
        step += a
        out[:, k] = step
    return out.reshape(n_runs, samples, values.shape[1])


def _run_labels(table: Table, label: np.ndarray | None, inv: np.ndarray, starts: np.ndarray,
                rows: np.ndarray, run_ids: np.ndarray, classes: Mapping[Any, str] | None,
                normal: Sequence[str]) -> dict[str, np.ndarray]:
    """Per-run labels: condition = class name, fault = 'none' for normal classes."""
    n_runs = run_ids.size
    if label is None:
        names = np.full(n_runs, "unknown")
    else:
        first = label[starts]
        mixed = label != first[inv]
        if mixed.any():
            k = int(np.flatnonzero(mixed)[0])
            raise DataError(
                f"{table.where}: run {run_ids[inv[k]]} has {table.name('label')!r} "
                f"{first[inv[k]].item()!r} and {label[k].item()!r} (at {table.name('row')} "
                f"{rows[k]}); "
                "a run must have one label"
            )
        names = np.array([_class_name(v, classes, table) for v in first.tolist()])
    is_normal = np.isin(names, list(normal))
    seeds = np.arange(n_runs, dtype=np.int64)
    if np.issubdtype(run_ids.dtype, np.integer):
        seeds = run_ids.astype(np.int64)
    return {
        "condition": names.astype(str),
        "fault": np.where(is_normal, "none", names).astype(str),
        "severity": np.where(is_normal, 0.0, np.nan),
        "seed": seeds,
        "run": run_ids.astype(str),
    }


def _class_name(value: Any, classes: Mapping[Any, str] | None, table: Table) -> str:
    if not classes:
        return str(value)
    for key in (value, str(value)):
        if key in classes:
            return str(classes[key])
    if isinstance(value, float) and value.is_integer() and int(value) in classes:
        return str(classes[int(value)])
    raise DataError(
        f"{table.where}: {table.name('label')!r} value {value!r} is not in data.classes "
        f"({', '.join(map(str, classes))}); add it to the map"
    )
