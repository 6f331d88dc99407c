"""One unit's history: its sessions as a table (CSV), the first alarm and the RHI trend, and a
chart of RHI and verdicts over time (PNG)."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from typing import Any

import numpy as np

from robodiag_fleet.records import Session

COLUMNS = ("run", "judged_at_utc", "run_id", "verdict", "alarm_by", "rhi", "rhi_level",
           "joint", "diagnosis", "work_hours")


def rows(history: Sequence[Session]) -> list[dict[str, Any]]:
    """One row per session, oldest first."""
    return [{"run": i + 1, "judged_at_utc": s.when, "run_id": s.run_id,
             "verdict": "FAULT" if s.fault else "OK", "alarm_by": " ".join(s.alarm_by),
             "rhi": s.rhi, "rhi_level": s.rhi_level, "joint": s.joint,
             "diagnosis": s.diagnosis, "work_hours": s.work_hours}
            for i, s in enumerate(history)]


def to_csv(table: Sequence[dict[str, Any]]) -> str:
    """The rows as CSV (empty cells for unknown values)."""
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in table:
        writer.writerow({k: ("" if row[k] is None else
                             f"{row[k]:.4f}" if isinstance(row[k], float) else row[k])
                         for k in COLUMNS})
    return out.getvalue()


def first_alarm(history: Sequence[Session]) -> Session | None:
    """The first session that found a fault."""
    return next((s for s in history if s.fault), None)


def rhi_trend(history: Sequence[Session]) -> float | None:
    """Least-squares slope of RHI per judged run (None with fewer than 2 RHI values)."""
    points = [(i, s.rhi) for i, s in enumerate(history) if s.rhi is not None]
    if len(points) < 2:
        return None
    x, y = np.array(points, dtype=float).T
    return float(np.polyfit(x, y, 1)[0])


def summary(unit: str, history: Sequence[Session]) -> dict[str, Any]:
    """The history's headline figures."""
    alarm = first_alarm(history)
    index = history.index(alarm) + 1 if alarm is not None else None
    rhis = [s.rhi for s in history if s.rhi is not None]
    return {"unit": unit, "sessions": len(history), "faults": sum(s.fault for s in history),
            "first_alarm_run": index,
            "first_alarm_at": alarm.when if alarm is not None else None,
            "first_alarm_joint": alarm.joint if alarm is not None else None,
            "first_rhi": rhis[0] if rhis else None, "latest_rhi": rhis[-1] if rhis else None,
            "rhi_trend_per_run": rhi_trend(history)}


def text(unit: str, robot: str, table: Sequence[dict[str, Any]], head: dict[str, Any]) -> str:
    """The history as a terminal table and its headline."""
    lines = [f"history of unit {unit} ({robot}): {head['sessions']} judged runs, "
             f"{head['faults']} with a fault"]
    fmt = "{:>7} {:19} {:7} {:>6} {:14} {:>5} {:24} {:>10}"
    lines.append(fmt.format("run", "judged at (UTC)", "verdict", "RHI", "level", "joint",
                            "diagnosis", "work hours"))
    for r in table:
        lines.append(fmt.format(
            r["run"], r["judged_at_utc"], r["verdict"],
            "-" if r["rhi"] is None else f"{r['rhi']:.3f}", r["rhi_level"] or "-",
            "-" if r["joint"] is None else r["joint"], (r["diagnosis"] or "-")[:24],
            "-" if r["work_hours"] is None else f"{r['work_hours']:g}"))
    if head["first_alarm_run"] is not None:
        joint = head["first_alarm_joint"]
        lines.append(f"first alarm: run {head['first_alarm_run']} at "
                     f"{head['first_alarm_at']} UTC"
                     + (f", joint {joint}" if joint is not None else ""))
    else:
        lines.append("first alarm: none")
    if head["rhi_trend_per_run"] is not None:
        lines.append(f"RHI {head['first_rhi']:.3f} -> {head['latest_rhi']:.3f} "
                     f"(trend {head['rhi_trend_per_run']:+.4f} per run)")
    return "\n".join(lines)


def chart(unit: str, history: Sequence[Session]) -> bytes:
    """PNG: RHI per session (level names as labels), faults marked, the first alarm drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.arange(1, len(history) + 1)
    rhi = np.array([np.nan if s.rhi is None else s.rhi for s in history])
    fig, ax = plt.subplots(figsize=(8, 3.6), dpi=100)
    ax.plot(x, rhi, "o-", color="tab:blue", label="RHI")
    faults = np.array([s.fault for s in history])
    if faults.any():
        y = np.where(np.isnan(rhi), 0.02, rhi)[faults]
        ax.plot(x[faults], y, "x", color="tab:red", ms=10, mew=2, label="fault detected")
    alarm = first_alarm(history)
    if alarm is not None:
        at = history.index(alarm) + 1
        ax.axvline(at, color="tab:red", ls="--", lw=1)
        ax.annotate(f"first alarm (run {at})", (at, 0.97), color="tab:red", fontsize=8,
                    ha="left", va="top", xytext=(4, 0), textcoords="offset points")
    ax.set_ylim(0, 1)
    ax.set_xlim(0.5, len(history) + 0.5)
    ax.set_xticks(x)
    ax.set_xlabel("judged run of the unit")
    ax.set_ylabel("robot health index")
    ax.set_title(f"unit {unit}: RHI and verdicts, {history[0].when} to {history[-1].when} UTC",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    out = io.BytesIO()
    fig.savefig(out, format="png")
    plt.close(fig)
    return out.getvalue()
