"""The FPDE fault report: the paper's Table 2 as rows, a terminal table, CSV and JSON."""

from __future__ import annotations

import csv
import io
import textwrap
from typing import Any

import numpy as np

NOT_FAULTY = "#"
#: Width of the terminal the report is laid out for.
WIDTH = 100


def columns(axes: list[str]) -> list[str]:
    """Table 2 columns: interval, CI/CV per end-effector variable, J per variable, fault."""
    ee = list(axes) + [f"{a}v" for a in axes]
    cols = ["interval"]
    for v in ee:
        cols += [f"CI{v}", f"CV{v}"]
    return cols + [f"J{v}" for v in ee] + ["fault"]


def time_columns(axes: list[str]) -> list[str]:
    """Columns added to Table 2 in the CSV: the interval's span and each CI as a time (s)."""
    return ["start_s", "end_s"] + [f"CI{v}_s" for v in list(axes) + [f"{a}v" for a in axes]]


def table_rows(det: dict[str, Any], cycle: int = 0) -> list[dict[str, str]]:
    """One row per interval of `cycle`; '#' where a variable is not faulty.

    CI is the 1-based sample number of the characteristic value (ms at 1 kHz, as in the paper);
    ``CI<v>_s`` the same instant in seconds, ``start_s``/``end_s`` the interval's span.
    """
    axes = list(det["axes"])
    ee = axes + [f"{a}v" for a in axes]
    faulty = np.asarray(det["faulty"])[cycle]
    ci = np.asarray(det["ci"])[cycle]
    cv = np.asarray(det["cv"])[cycle]
    explains = np.asarray(det["joint_explains"])[cycle]
    dt = float(det["sample_time"])
    edges = np.asarray(det["edges"])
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
        row["start_s"] = f"{edges[j] * dt:.3f}"
        row["end_s"] = f"{edges[j + 1] * dt:.3f}"
        for e, v in enumerate(ee):
            row[f"CI{v}_s"] = f"{ci[j, e] * dt:.3f}" if faulty[j, e] else NOT_FAULTY
        rows.append(row)
    return rows


def format_table(rows: list[dict[str, str]], cols: list[str], width: int = WIDTH) -> str:
    """Table 2 within `width` columns: the interval's span in seconds after its number, each CI
    as a time in seconds, joints listed without spaces; a long fault list continues on the next
    line under its column."""
    ee = [c[2:] for c in cols if c.startswith("CI")]
    head = ["interval", "time (s)"] + [c for c in cols if c not in ("interval", "fault")]

    def cell(r: dict[str, str], c: str) -> str:
        if c == "time (s)":
            return f"{float(r['start_s']):.2f}-{float(r['end_s']):.2f}"
        if c.startswith("CI") and c[2:] in ee:
            return r.get(f"{c}_s", r[c])
        return r[c].replace(", ", ",") if c.startswith("J") else r[c]

    cells = [[cell(r, c) for c in head] for r in rows]
    size = [max(len(h), *(len(x[i]) for x in cells)) for i, h in enumerate(head)]

    def line(values: list[str]) -> str:
        return " ".join(v.rjust(w) for v, w in zip(values, size, strict=True))

    indent = len(line(head)) + 2
    room = max(12, width - indent)
    out = [line(head) + "  fault", "-" * min(width, indent + 5)]
    for r, values in zip(rows, cells, strict=True):
        parts = textwrap.wrap(r["fault"], room, break_on_hyphens=False) or [r["fault"]]
        out.append(line(values) + "  " + parts[0])
        out += [" " * indent + part for part in parts[1:]]
    return "\n".join(out)


def legend(axes: list[str]) -> str:
    """Every abbreviation of the terminal Table 2 explained once, wrapped to 100 columns."""
    ee = list(axes) + [f"{a}v" for a in axes]
    parts = [
        "interval: one of the cycle's intervals, time (s) its span in seconds",
        f"CI<v>: the characteristic instant, the time (s) of the sample farthest outside its "
        f"bound, of end-effector variable <v> ({', '.join(axes)}: position; "
        f"{', '.join(ee[len(axes):])}: velocity); CV<v>: the variable's value there (m, m/s)",
        "J<v>: the joints that explain the faulty variable <v>",
        "fault: the faulty components: J<i> joint i, L<i> link i, S:<channel> a sensor, M<v> a "
        "modelling error (no joint or link explains <v>); #: not faulty",
    ]
    out = ["Legend (the paper's Table 2):"]
    for part in parts:
        out += textwrap.wrap(part, WIDTH, initial_indent="  ", subsequent_indent="    ",
                             break_on_hyphens=False)
    return "\n".join(out)


def describe(component: str) -> str:
    """A component name in words: ``J2`` joint 2, ``L2`` link 2, ``S:q_fb_1``, ``Myv``."""
    if component.startswith("S:"):
        return f"{component} (sensor {component[2:]})"
    if component[:1] in "JL" and component[1:].isdigit():
        return f"{component} ({'joint' if component[0] == 'J' else 'link'} {component[1:]})"
    if component.startswith("M"):
        return f"{component} (modelling error in {component[1:]})"
    return component


def to_csv(det: dict[str, Any]) -> str:
    """Table 2 rows of every cycle, with a leading `cycle` column (0-based) and the interval's
    span and the CIs in seconds as trailing columns."""
    cols = columns(list(det["axes"])) + time_columns(list(det["axes"]))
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
