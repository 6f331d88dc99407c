"""Cycles from the data: cut continuous runs into cycles (the map's ``cycles:`` section).

A continuous log (one run per file or per bag, no cycle column) is cut into cycles before
assembly, by one of:

- ``by: column``: a new cycle where a column (program line, marker, cycle counter) changes;
- ``by: time``: fixed windows of ``window`` seconds from ``offset``;
- ``by: motion``: the turning points of one joint's motion (the commanded angle, else the
  measured one): a cycle starts where the joint leaves rest at the low end of its travel
  (else where it last was near it) before it rises through the middle of it (a Schmitt
  trigger, so noise does not add cycles).

Every piece is then compared with the run's typical cycle: a piece shorter than
``min_length``, whose length differs from the median by more than ``length_tolerance``, or
whose time-normalised motion differs from the median shape by more than ``shape_tolerance``
(RMS distance over the joints' travel) is set aside, with the reason. Pieces are found per
block of rows of one run and one label, so a change of condition is always a boundary.
Vectorised over rows (cumulative maxima; kept rows taken as slices of whole ranges); no loop
per row.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag_io.assemble import Table
from robodiag_io.channel_map import MappedChannel

METHODS = ("column", "time", "motion")
#: Motion kinds tried, in order, for ``by: motion`` (commanded, else measured).
MOTION_KINDS = ("q_cmd", "q_fb")
#: Points of the time-normalised shape each piece is compared on.
SHAPE_POINTS = 64
#: Schmitt levels on the joint's travel (0 = low end, 1 = high end): a cycle starts where the
#: joint was last at or below LOW before it rises through HIGH.
LOW_LEVEL = 0.05
HIGH_LEVEL = 0.5
#: At or below this share of the travel the joint is at rest at the low end.
REST_LEVEL = 0.002
#: Percentiles that define the travel (robust to a spike).
TRAVEL_PERCENTILES = (1.0, 99.0)


@dataclass(frozen=True)
class CycleSettings:
    """The map's ``cycles:`` section; the single source of its defaults.

    Attributes:
        by: ``column``, ``time`` or ``motion``.
        column: the column (or bag field) that marks cycles (``by: column``).
        window, offset: seconds per cycle and where the first starts (``by: time``).
        signal: ``q_cmd`` or ``q_fb``: the motion that cuts (null: commanded, else measured).
        joint: the joint whose turning points cut (null: the one of largest travel).
        min_length: shortest cycle kept (s).
        length_tolerance: largest relative difference from the run's median cycle length.
        shape_tolerance: largest RMS distance of the time-normalised motion from the run's
            median shape, as a share of each joint's travel.
    """

    by: str = "motion"
    column: str | None = None
    window: float | None = None
    offset: float = 0.0
    signal: str | None = None
    joint: int | None = None
    min_length: float = 0.0
    length_tolerance: float = 0.2
    shape_tolerance: float = 0.1

    @classmethod
    def parse(cls, node: Any, where: str = "data.cycles") -> CycleSettings | None:
        if node is None:
            return None
        if not isinstance(node, Mapping):
            raise ConfigError(f"{where} must be a mapping {{by: column|time|motion, ...}}")
        allowed = {f.name for f in fields(cls)}
        unknown = sorted(set(node) - allowed)
        if unknown:
            raise ConfigError(f"{where}: unknown key(s) {unknown}; allowed: "
                              f"{', '.join(sorted(allowed))}")
        s = cls(**dict(node))
        if s.by not in METHODS:
            raise ConfigError(f"{where}.by: '{s.by}' is not one of {', '.join(METHODS)}")
        if s.by == "column" and not (isinstance(s.column, str) and s.column):
            raise ConfigError(f"{where}: by: column needs 'column:' naming the cycle column")
        if s.by == "time" and not (isinstance(s.window, (int, float)) and s.window > 0):
            raise ConfigError(f"{where}: by: time needs 'window:' > 0 s, got {s.window!r}")
        if s.signal is not None and s.signal not in MOTION_KINDS:
            raise ConfigError(f"{where}.signal: '{s.signal}' is not one of "
                              f"{', '.join(MOTION_KINDS)} (or null)")
        for key in ("min_length", "length_tolerance", "shape_tolerance"):
            value = getattr(s, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
                raise ConfigError(f"{where}.{key} must be a number >= 0, got {value!r}")
        return s


@dataclass
class Segmentation:
    """What the cutting found, per run, for the stage's text and summary."""

    method: str
    runs: dict[str, dict[str, Any]] = field(default_factory=dict)
    lengths: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    starts_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    names: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=str))  # per cycle

    def summary(self) -> dict[str, Any]:
        return {"method": self.method, "runs": self.runs,
                "cycles": int(sum(r["cycles"] for r in self.runs.values())),
                "set_aside": int(sum(r["set_aside"] for r in self.runs.values()))}

    def text(self) -> str:
        parts = []
        for run, r in self.runs.items():
            why = "; ".join(f"{n} {reason}" for reason, n in r["reasons"].items())
            parts.append(f"{run}: {r['cycles']} cycle(s)" + (
                f", {r['set_aside']} set aside ({why})" if r["set_aside"] else ""))
        return f"cut by {self.method}: " + ", ".join(parts)


def _blocks(table: Table) -> tuple[np.ndarray, list[str]]:
    """Start index of each block of rows of one run and one label, and its name."""
    n = table.values.shape[0]
    change = np.zeros(n, dtype=bool)
    change[0] = True
    names = []
    for part in (table.run, table.label):
        if part is not None:
            arr = np.asarray(part)
            change[1:] |= arr[1:] != arr[:-1]
    starts = np.flatnonzero(change)
    for s in starts.tolist():
        bits = []
        if table.run is not None:
            bits.append(Path(str(np.asarray(table.run)[s])).name)
        if table.label is not None:
            bits.append(str(np.asarray(table.label)[s]))
        names.append(" ".join(bits) or "run")
    return starts, names


def _motion(table: Table, channels: Sequence[MappedChannel], settings: CycleSettings
            ) -> tuple[np.ndarray, int, str]:
    """(rows x joints motion, column of the cutting joint within it, its kind)."""
    kinds = (settings.signal,) if settings.signal else MOTION_KINDS
    for kind in kinds:
        cols = [k for k, c in enumerate(channels) if c.spec.kind == kind]
        if cols:
            break
    else:
        raise ConfigError(
            f"{table.where}: data.cycles by: motion needs {' or '.join(kinds)} channels in the "
            "map; map the joint angles, or cut by: column / by: time"
        )
    motion = _columns(table.values, cols)
    joints = [channels[k].spec.joint for k in cols]
    if settings.joint is not None:
        if settings.joint not in joints:
            raise ConfigError(f"{table.where}: data.cycles.joint {settings.joint} has no {kind} "
                              f"channel (joints: {', '.join(map(str, joints))})")
        return motion, joints.index(settings.joint), kind
    travel = [np.subtract(*np.percentile(np.ascontiguousarray(motion[:, k]),
                                         TRAVEL_PERCENTILES)[::-1]) for k in range(len(cols))]
    return motion, int(np.argmax(travel)), kind


def _columns(values: np.ndarray, cols: list[int]) -> np.ndarray:
    """values[:, cols], a view (no copy) when the columns are evenly spaced."""
    steps = np.diff(cols)
    if len(cols) > 1 and (steps == steps[0]).all() and steps[0] > 0:
        return values[:, cols[0] : cols[-1] + 1 : int(steps[0])]
    return values[:, cols]


def _motion_starts(signal: np.ndarray) -> np.ndarray:
    """Cycle starts in one block: the last row at the low end before each rise through mid."""
    lo, hi = np.percentile(signal, TRAVEL_PERCENTILES)
    if not hi > lo:
        return np.zeros(0, dtype=np.int64)
    u = (signal - lo) / (hi - lo)
    idx = np.arange(u.size)
    low = u <= LOW_LEVEL
    event = np.where(u >= HIGH_LEVEL, idx, -1)
    last_high = np.maximum.accumulate(event)
    last_low = np.maximum.accumulate(np.where(low, idx, -1))
    state_high = last_high > last_low  # Schmitt trigger state per row
    rise = np.flatnonzero(state_high[1:] & ~state_high[:-1]) + 1
    fall = np.flatnonzero(~state_high[1:] & state_high[:-1]) + 1
    low_since = np.concatenate([[0], fall])[np.searchsorted(fall, rise)]
    # back from the low level to where the joint left rest, when it rested in this low phase
    last_rest = np.maximum.accumulate(np.where(u <= REST_LEVEL, idx, -1))[rise]
    starts = np.where(last_rest >= low_since, last_rest, last_low[rise])
    return np.unique(starts[starts >= 0])


def _starts(table: Table, channels: Sequence[MappedChannel], settings: CycleSettings,
            motion: np.ndarray | None, joint_col: int, b0: int, b1: int,
            column: np.ndarray | None) -> np.ndarray:
    """Piece starts (absolute rows) of block [b0, b1)."""
    if settings.by == "column":
        assert column is not None  # cut reads the column to cut by
        col = column[b0:b1]
        change = np.flatnonzero(col[1:] != col[:-1]) + 1
        return np.concatenate([[0], change]) + b0
    if settings.by == "time":
        t = _block_time(table, b0, b1)
        k = np.floor((t - t[0] - settings.offset) / settings.window).astype(np.int64)
        change = np.flatnonzero(k[1:] != k[:-1]) + 1
        return np.concatenate([[0], change]) + b0
    assert motion is not None  # cut reads the motion to cut by (or refuses the data)
    s = _motion_starts(motion[b0:b1, joint_col])
    return np.unique(np.concatenate([[0], s])) + b0


def _block_time(table: Table, b0: int, b1: int) -> np.ndarray:
    if table.time is None:
        raise ConfigError(f"{table.where}: data.cycles by: time needs a time column")
    return np.asarray(table.time[b0:b1], dtype=np.float64)


def _shapes(motion: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """(pieces, SHAPE_POINTS, joints): each piece's motion at evenly spaced instants."""
    frac = np.linspace(0.0, 1.0, SHAPE_POINTS)
    pos = starts[:, None] + frac[None, :] * (ends - starts - 1)[:, None]
    left = np.floor(pos).astype(np.int64)
    right = np.minimum(left + 1, (ends - 1)[:, None])
    w = (pos - left)[..., None]
    return motion[left] * (1.0 - w) + motion[right] * w


def cut(table: Table, channels: Sequence[MappedChannel], settings: CycleSettings,
        sample_time: float | None) -> tuple[Table, Segmentation]:
    """`table` with one run per kept cycle (rows of set-aside pieces dropped) and the report."""
    n = table.values.shape[0]
    if n == 0:
        return table, Segmentation(settings.by)
    if table.time is not None and not _in_order(table):
        order = np.lexsort((np.asarray(table.time, dtype=np.float64), _block_key(table)))
        table = _take(table, order)
    column = None
    if settings.by == "column":
        column = _cycle_column(table, channels, settings)
    motion, joint_col, _ = (None, 0, "")
    if settings.by == "motion" or settings.shape_tolerance > 0:
        try:
            motion, joint_col, _ = _motion(table, channels, settings)
        except ConfigError:
            if settings.by == "motion":
                raise
    blocks, names = _blocks(table)
    bounds = np.append(blocks, n)
    seg = Segmentation(settings.by)
    keep_starts, keep_ends, keep_runs = [], [], []
    step = _step(table, sample_time)
    for b, name in enumerate(names):
        b0, b1 = int(bounds[b]), int(bounds[b + 1])
        starts = _starts(table, channels, settings, motion, joint_col, b0, b1, column)
        ends = np.append(starts[1:], b1)
        reasons = _set_aside(table, motion, starts, ends, settings, step)
        kept = reasons == ""
        counted: dict[str, int] = {}
        for r in reasons[~kept].tolist():
            counted[r] = counted.get(r, 0) + 1
        seg.runs[name] = {"pieces": int(starts.size), "cycles": int(kept.sum()),
                          "set_aside": int((~kept).sum()), "reasons": counted}
        keep_starts.append(starts[kept])
        keep_ends.append(ends[kept])
        keep_runs += [f"{name}#{k}" for k in range(int(kept.sum()))]
    s = np.concatenate(keep_starts) if keep_starts else np.zeros(0, dtype=np.int64)
    e = np.concatenate(keep_ends) if keep_ends else np.zeros(0, dtype=np.int64)
    if s.size == 0:
        per_run = ", ".join(f"{k}: {v['pieces']} piece(s), none kept" for k, v in seg.runs.items())
        raise DataError(f"{table.where}: data.cycles (by {settings.by}) found no cycle ({per_run});"
                        " check the cycles settings or the motion in the log")
    lengths = e - s
    cut_table = _take_ranges(table, s, e)
    cut_table.run = np.repeat(np.arange(len(keep_runs)), lengths)  # ints: fast to group
    seg.names = np.asarray(keep_runs)
    seg.lengths = lengths.astype(np.int64)
    seg.starts_s = (np.asarray(table.time)[s] if table.time is not None else s * (step or 0.0))
    return cut_table, seg


def _step(table: Table, sample_time: float | None) -> float | None:
    if sample_time:
        return float(sample_time)
    if table.time is not None and table.values.shape[0] > 1:
        d = np.diff(np.asarray(table.time, dtype=np.float64))
        d = d[d > 0]
        return float(np.median(d)) if d.size else None
    return None


def _set_aside(table: Table, motion: np.ndarray | None, starts: np.ndarray, ends: np.ndarray,
               settings: CycleSettings, step: float | None) -> np.ndarray:
    """Per piece: '' (kept) or why it is set aside."""
    n = starts.size
    reasons = np.full(n, "", dtype=object)
    length = (ends - starts).astype(np.float64)
    seconds = length * step if step else length
    if step:
        short = seconds < settings.min_length
        reasons[short] = f"shorter than min_length {settings.min_length:g} s"
    too_few = length < 2
    reasons[too_few] = "fewer than 2 samples"
    ok = reasons == ""
    if ok.sum() < 1:
        return reasons
    median = float(np.median(length[ok]))
    off = np.abs(length / median - 1.0) > settings.length_tolerance
    reasons[ok & off] = (f"length differs from the median {median * (step or 1):.4g} "
                         f"{'s' if step else 'rows'} by more than {settings.length_tolerance:g}")
    ok = reasons == ""
    if motion is None or settings.shape_tolerance <= 0 or ok.sum() < 2:
        return reasons
    shapes = _shapes(motion, starts[ok], ends[ok])
    typical = np.median(shapes, axis=0)
    travel = np.ptp(typical, axis=0)
    travel = np.where(travel > 0, travel, 1.0)
    dist = np.sqrt((((shapes - typical) / travel) ** 2).mean(axis=(1, 2)))
    idx = np.flatnonzero(ok)
    bad = dist > settings.shape_tolerance
    reasons[idx[bad]] = (f"motion differs from the typical cycle by more than shape_tolerance "
                         f"{settings.shape_tolerance:g}")
    return reasons


def _block_key(table: Table) -> np.ndarray:
    """Per-row block number (run and label in order of first appearance) for sorting."""
    n = table.values.shape[0]
    key = np.zeros(n, dtype=np.int64)
    for part in (table.run, table.label):
        if part is not None:
            _, first, inv = np.unique(np.asarray(part), return_index=True, return_inverse=True)
            rank = np.argsort(np.argsort(first))
            key = key * (first.size + 1) + rank[inv.ravel()]
    return key


def _in_order(table: Table) -> bool:
    """Rows already grouped by block (run, label) and in time order within each block."""
    key = _block_key(table)
    time = np.asarray(table.time, dtype=np.float64)
    step = np.diff(key)
    return bool((step >= 0).all() and (np.diff(time)[step == 0] >= 0).all())


def _take_ranges(table: Table, starts: np.ndarray, ends: np.ndarray) -> Table:
    """The rows of the ranges [starts, ends) in order: adjacent ranges merged, then slices
    (a view for one range, one copy per range otherwise), never a gather per row."""
    joined = np.flatnonzero(starts[1:] != ends[:-1]) + 1
    lo = starts[np.concatenate([[0], joined])].tolist()
    hi = ends[np.concatenate([joined - 1, [ends.size - 1]])].tolist()

    def pick(a: Any) -> Any:
        if a is None:
            return None
        a = np.asarray(a)
        return a[lo[0] : hi[0]] if len(lo) == 1 else np.concatenate(
            [a[i:j] for i, j in zip(lo, hi, strict=True)])

    rows = np.concatenate([np.arange(i, j) for i, j in zip(lo, hi, strict=True)])
    return Table(where=table.where, values=pick(table.values), run=pick(table.run),
                 time=pick(table.time), label=pick(table.label),
                 rows=pick(table.rows) if table.rows is not None else rows,
                 names=dict(table.names), extra={k: pick(v) for k, v in table.extra.items()})


def _take(table: Table, rows: np.ndarray) -> Table:
    def pick(a: Any) -> Any:
        return None if a is None else np.asarray(a)[rows]

    return Table(where=table.where, values=table.values[rows], run=pick(table.run),
                 time=pick(table.time), label=pick(table.label),
                 rows=pick(table.rows) if table.rows is not None else rows,
                 names=dict(table.names), extra={k: np.asarray(v)[rows]
                                                 for k, v in table.extra.items()})


def _cycle_column(table: Table, channels: Sequence[MappedChannel],
                  settings: CycleSettings) -> np.ndarray:
    if settings.column in table.extra:
        return np.asarray(table.extra[settings.column])
    for k, c in enumerate(channels):
        if c.source == settings.column or c.spec.name == settings.column:
            return table.values[:, k]
    raise ConfigError(f"{table.where}: data.cycles.column '{settings.column}' is not read; "
                      "name a column of the file")
