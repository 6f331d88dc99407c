"""Data sanity: refuse real data that would be read without an error but mean something else.

Run on every source's rows before they are assembled (:func:`check`, from
``MappedSource.assemble``). Always refused: time stamps that are not finite or beyond
:data:`MAX_TIME_S`. Refused by default, each with the setting that accepts it named in the
message (``data.sanity.<key>``, null or false turns the check off):

- ``max_gap_share``: a gap in the time stamps longer than this share of its run (one row at
  t = -1e9 s would make the rest of the run an interpolated line); not applied when
  ``data.max_gap`` (seconds) is given;
- ``max_step_ratio``: a median time step this many times larger or smaller than
  ``data.sample_time`` (millisecond stamps read as seconds); the message names the
  ``data.time_unit`` that fits;
- ``joint_limits``: joint angles beyond the robot's joint limits (``robot.joints[i].limits_deg``)
  by more than ``limit_margin_deg``; for a robot without limits, beyond ``2*pi*max_turns`` rad
  (degrees labelled radians);
- ``complete_lines``: a text table whose last line does not end with a newline (a file cut
  mid-line: the last value may be partial).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from robodiag import filecheck
from robodiag.errors import ConfigError, DataError
from robodiag_io.assemble import Table, Timing
from robodiag_io.channel_map import TIME_UNITS, MappedChannel

#: Largest magnitude of a time stamp in seconds (Unix time of the year 2286); beyond it a
#: stamp is in another unit, or damaged.
MAX_TIME_S = 1e10
#: Channel kinds that are joint angles (rad).
ANGLE_KINDS = ("q_cmd", "q_fb", "q_motor")
#: Largest array resampling may make (bytes); beyond it the time stamps, not the memory, are
#: wrong (one stamp at -1e9 s makes 1e11 samples of a 1 s run).
MAX_RESAMPLED_BYTES = 1 << 30
_UNIT_NAMES = {"s": "seconds", "ms": "milliseconds", "us": "microseconds", "ns": "nanoseconds"}


@dataclass(frozen=True)
class Sanity:
    """The ``data.sanity`` settings (the single source of their defaults)."""

    max_gap_share: float | None = 0.1
    max_step_ratio: float | None = 10.0
    joint_limits: bool = True
    limit_margin_deg: float = 5.0
    max_turns: float = 2.0
    complete_lines: bool = True

    @classmethod
    def checked(cls, raw: Mapping[str, Any] | None, where: str = "data") -> Sanity:
        """The settings of a ``sanity:`` mapping; ConfigError naming a wrong key or value."""
        if raw is None:
            return cls()
        if not isinstance(raw, Mapping):
            raise ConfigError(f"{where}.sanity must be a mapping of "
                              f"{', '.join(f.name for f in fields(cls))}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(map(str, raw)) - known)
        if unknown:
            raise ConfigError(f"{where}.sanity: unknown key(s) {', '.join(unknown)}; known: "
                              f"{', '.join(sorted(known))}")
        values = dict(raw)
        for key in ("joint_limits", "complete_lines"):
            if key in values and not isinstance(values[key], bool):
                raise ConfigError(f"{where}.sanity.{key} must be true or false, got "
                                  f"{values[key]!r}")
        nullable = ("max_gap_share", "max_step_ratio")
        for key, low in (("max_gap_share", 0.0), ("max_step_ratio", 1.0),
                         ("limit_margin_deg", None), ("max_turns", 0.0)):
            if key not in values or (values[key] is None and key in nullable):
                continue
            value = values[key]
            ok = not isinstance(value, bool) and isinstance(value, (int, float)) and \
                math.isfinite(value) and (value >= 0 if low is None else value > low)
            if not ok:
                bound = ">= 0" if low is None else f"> {low:g}"
                null = " or null" if key in nullable else ""
                raise ConfigError(f"{where}.sanity.{key} must be a finite number {bound}{null}, "
                                  f"got {value!r}")
            values[key] = float(value)
        return cls(**values)


def robot_joint_limits(robot: Any) -> dict[int, tuple[float, float]] | None:
    """{1-based joint: (low, high) rad} of a robot config's ``joints[i].limits_deg``; None if
    the robot gives no joints (a data-only robot)."""
    if robot is None or not hasattr(robot, "get"):
        return None
    joints = robot.get("joints")
    if not joints or isinstance(joints, (str, bytes)):
        return None
    limits: dict[int, tuple[float, float]] = {}
    for j, joint in enumerate(joints, start=1):
        deg = joint.get("limits_deg") if hasattr(joint, "get") else None
        if deg is not None and len(deg) == 2:
            limits[j] = (math.radians(float(deg[0])), math.radians(float(deg[1])))
    return limits


def check(table: Table, channels: list[MappedChannel], settings: Sanity,
          timing: Timing, time_unit: str | None = None,
          joint_limits: Mapping[int, tuple[float, float]] | None = None,
          cut_line: int | None = None) -> None:
    """DataError on the first insane part of `table` (see the module docstring).

    `time_unit` is the unit the source read its time column in (None: fixed, e.g. a bag's
    nanoseconds); `cut_line` the 1-based number of a last line without a newline, if any.
    """
    if cut_line is not None:
        check_cut_line(table, cut_line, settings)
    if table.time is not None:
        _check_time(table, settings, timing, time_unit)
    if settings.joint_limits:
        _check_angles(table, channels, settings, joint_limits)


def _row(table: Table, i: int) -> int:
    return int(table.rows[i]) if table.rows is not None else int(i)


def _check_time(table: Table, settings: Sanity, timing: Timing, time_unit: str | None) -> None:
    sample_time = timing.sample_time
    time = np.asarray(table.time, dtype=np.float64)
    if time.size == 0:
        return
    finite = np.isfinite(time)
    bad = ~finite | (np.abs(np.where(finite, time, 0.0)) > MAX_TIME_S)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        what = "is not finite" if not finite[i] else f"is {time[i]:.3g} s, beyond {MAX_TIME_S:g} s"
        raise DataError(
            f"{table.where}: {table.name('time')!r} at {table.name('row')} {_row(table, i)} "
            f"{what}; fix the stamp{', or set data.time_unit' if time_unit else ''}"
        )
    run = np.zeros(time.size, dtype=np.int64) if table.run is None else \
        np.unique(np.asarray(table.run), return_inverse=True)[1].ravel()
    order = np.lexsort((time, run))
    t, r = time[order], run[order]
    same = r[1:] == r[:-1]
    steps = np.diff(t)[same]
    if steps.size == 0:
        return
    positive = steps[steps > 0]
    median = float(np.median(positive)) if positive.size else 0.0
    if sample_time and median > 0 and settings.max_step_ratio is not None:
        ratio = median / sample_time
        if not 1.0 / settings.max_step_ratio <= ratio <= settings.max_step_ratio:
            raise DataError(f"{table.where}: the median step of {table.name('time')!r} is "
                            f"{median:.4g} s, {ratio:.3g} times data.sample_time={sample_time:g}"
                            f" s; {_unit_hint(median, sample_time, time_unit)}")
    first = np.flatnonzero(np.concatenate([[True], ~same]))
    last = np.concatenate([first[1:] - 1, [t.size - 1]])
    duplicated = timing.duplicates == "error" and bool((steps == 0).any())
    # assembly names duplicated stamps first; a data.max_gap given is the run's gap rule
    if settings.max_gap_share is not None and not duplicated and timing.max_gap is None:
        _check_gaps(table, settings, t, order, same, first, last, sample_time or median)
    _check_grid(table, t, first, last, sample_time or median)


def _check_gaps(table: Table, settings: Sanity, t: np.ndarray, order: np.ndarray,
                same: np.ndarray, first: np.ndarray, last: np.ndarray, step: float) -> None:
    """No gap longer than ``max_gap_share`` of its run (`t` sorted by run, then time)."""
    span = np.repeat(t[last] - t[first], np.diff(np.concatenate([first, [t.size]])))
    gap = np.where(same, np.diff(t), 0.0)
    share = np.divide(gap, span[1:], out=np.zeros_like(gap), where=span[1:] > 0)
    k = int(np.argmax(share))
    if share[k] > float(settings.max_gap_share or 0.0) and gap[k] > 1.5 * step:
        rows = (_row(table, int(order[k])), _row(table, int(order[k + 1])))
        raise DataError(
            f"{table.where}: a gap of {gap[k]:.6g} s in {table.name('time')!r} between "
            f"{table.name('row')}s {min(rows)} and {max(rows)} is {share[k]:.0%} of its run "
            f"(more than data.sanity.max_gap_share={settings.max_gap_share:g}); cut the run "
            "there, or set data.sanity.max_gap_share=null to interpolate across it"
        )


def _check_grid(table: Table, t: np.ndarray, first: np.ndarray, last: np.ndarray,
                step: float) -> None:
    """Resampling onto `step` must fit :data:`MAX_RESAMPLED_BYTES` (always checked)."""
    if not step > 0:
        return
    spans = t[last] - t[first]
    k = int(np.argmin(spans))
    grid = float(spans[k]) / step + 1.0
    need = grid * first.size * table.values.shape[1] * 8.0
    if need > MAX_RESAMPLED_BYTES:
        raise DataError(
            f"{table.where}: the shortest run spans {spans[k]:.6g} s ({table.name('time')!r}), "
            f"{grid:.3g} samples at {step:g} s; resampling {first.size} run(s) would take "
            f"{filecheck.human_size(need)}; check the time stamps (one far from the others?) "
            "and data.time_unit"
        )


def _unit_hint(median: float, sample_time: float, time_unit: str | None) -> str:
    """Which ``data.time_unit`` makes the median step fit the sample time, if one does."""
    if time_unit in TIME_UNITS:
        raw = median / TIME_UNITS[time_unit]
        best = min(TIME_UNITS, key=lambda u: abs(math.log(raw * TIME_UNITS[u] / sample_time)))
        fit = raw * TIME_UNITS[best] / sample_time
        if best != time_unit and 0.5 <= fit <= 2.0:
            return (f"the stamps look like {_UNIT_NAMES[best]}: set time_unit: {best} "
                    f"(data.time_unit={best})")
    return ("check data.sample_time and the time column, or set data.sanity.max_step_ratio=null "
            "to resample anyway")


def _check_angles(table: Table, channels: list[MappedChannel], settings: Sanity,
                  limits: Mapping[int, tuple[float, float]] | None) -> None:
    margin = math.radians(settings.limit_margin_deg)
    bound = 2.0 * math.pi * settings.max_turns
    for k, ch in enumerate(channels):
        spec = ch.spec
        if spec.kind not in ANGLE_KINDS or spec.unit != "rad":
            continue
        if limits is not None and spec.joint is not None and spec.joint in limits:
            low, high = limits[spec.joint]
            low, high = low - margin, high + margin
            what = (f"robot joint {spec.joint}'s limits [{math.degrees(low + margin):g}, "
                    f"{math.degrees(high - margin):g}] deg (+- data.sanity.limit_margin_deg="
                    f"{settings.limit_margin_deg:g})")
        else:
            low, high = -bound, bound
            what = (f"+-{bound:.4g} rad ({settings.max_turns:g} turns, "
                    "data.sanity.max_turns; the robot gives no joint limits)")
        col = table.values[:, k]
        out = np.isfinite(col) & ((col < low) | (col > high))  # assembly names non-finite
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise DataError(
                f"{table.where}: {ch.source!r} ({spec.name}) at {table.name('row')} "
                f"{_row(table, i)} is {col[i]:.4g} rad, beyond {what}; check the column's "
                "unit in the channel map (degrees given as rad?), or set "
                "data.sanity.joint_limits=false"
            )


def check_cut_line(table: Table, cut_line: int, settings: Sanity) -> None:
    """DataError for a file whose last line (number `cut_line`) has no newline."""
    if settings.complete_lines:
        raise DataError(
            f"{table.where}: the last {table.name('row')} ({table.name('row')} {cut_line}) does "
            "not end with a newline: the file looks cut off and its last value may be partial; "
            "complete or drop that line, or set data.sanity.complete_lines=false"
        )
