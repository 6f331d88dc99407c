"""The FPDE fault report: the paper's Table 2 as rows, a terminal table, CSV and JSON."""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

NOT_FAULTY = "#"


def columns(axes: list[str]) -> list[str]:
    """Table 2 columns: interval, CI/CV per end-effector variable, J per variable, fault."""
    ee = list(axes) + [f"{a}v" for a in axes]
    cols = ["interval"]
    for v in ee:
        cols += [f"CI{v}", f"CV{v}"]
    return cols + [f"J{v}" for v in ee] + ["fault"]


def table_rows(det: dict[str, Any], cycle: int = 0) -> list[dict[str, str]]:
    """One row per interval of `cycle`; '#' where a variable is not faulty.

    CI is the 1-based sample number of the characteristic value (ms at 1 kHz, as in the paper).
    """
    axes = list(det["axes"])
    ee = axes + [f"{a}v" for a in axes]
    faulty = np.asarray(det["faulty"])[cycle]
    ci = np.asarray(det["ci"])[cycle]
    cv = np.asarray(det["cv"])[cycle]
    explains = np.asarray(det["joint_explains"])[cycle]
    rows = []
    for j in range(faulty.shape[0]):
        row = {"interval": str(j + 1)}
        for e, v in enumerate(ee):
            hit = bool(faulty[j, e])
            row[f"CI{v}"] = str(int(ci[j, e]) + 1) if hit else NOT_FAULTY
            row[f"CV{v}"] = f"{cv[j, e]:.3f}" if hit else NOT_FAULTY
            joints = [f"J{i + 1}" for i in np.flatnonzero(explains[j, e])]
            row[f"J{v}"] = ", ".join(joints) or NOT_FAULTY
        row["fault"] = ", ".join(det["faults"][cycle][j]) or NOT_FAULTY
        rows.append(row)
    return rows


def format_table(rows: list[dict[str, str]], cols: list[str]) -> str:
    """Fixed-width text table."""
    width = {c: max(len(c), *(len(r[c]) for r in rows)) for c in cols}
    line = "  ".join(c.rjust(width[c]) if c != "fault" else c for c in cols)
    out = [line, "-" * len(line)]
    for r in rows:
        out.append("  ".join(r[c].rjust(width[c]) if c != "fault" else r[c] for c in cols))
    return "\n".join(out)


def to_csv(det: dict[str, Any]) -> str:
    """Table 2 rows of every cycle, with a leading `cycle` column (0-based)."""
    cols = columns(list(det["axes"]))
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["cycle"] + cols)
    for c in range(len(det["faults"])):
        for row in table_rows(det, c):
            writer.writerow([c] + [row[k] for k in cols])
    return buf.getvalue()


def to_json(det: dict[str, Any], reactions: list[dict]) -> dict[str, Any]:
    """JSON report: per cycle, per faulty interval, characteristic values and faults."""
    axes = list(det["axes"])
    ee = axes + [f"{a}v" for a in axes]
    dt = float(det["sample_time"])
    edges = np.asarray(det["edges"])
    cycles = []
    for c, per_interval in enumerate(det["faults"]):
        intervals = []
        for j, faults in enumerate(per_interval):
            if not faults:
                continue
            chars = {}
            for e, v in enumerate(ee):
                if det["faulty"][c, j, e]:
                    chars[v] = {
                        "sample": int(det["ci"][c, j, e]) + 1,
                        "time_s": round(float(det["ci"][c, j, e]) * dt, 6),
                        "value": float(det["cv"][c, j, e]),
                        "outside_by": float(det["deviation"][c, j, e]),
                    }
            intervals.append(
                {
                    "interval": j + 1,
                    "start_s": round(float(edges[j]) * dt, 6),
                    "end_s": round(float(edges[j + 1]) * dt, 6),
                    "characteristic_values": chars,
                    "faults": list(faults),
                }
            )
        cycles.append(
            {
                "cycle": c,
                "fault_detected": bool(det["fault_detected"][c]),
                "faulty_intervals": intervals,
                "reaction": reactions[c] if c < len(reactions) else None,
            }
        )
    return {"axes": axes, "notes": list(det.get("notes", [])), "cycles": cycles}
