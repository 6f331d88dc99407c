"""The detect stage's outputs: per-cycle table (paper 001 Tables 2-3), summary, bundle, charts."""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

from robodiag_spc.plots import batch_figure, chart_figure, pick_cycles


def _labels(rec: Any, key: str, default: Any) -> list[Any]:
    values = rec.labels.get(key)
    if values is None:
        return [default] * rec.n_cycles
    return np.asarray(values).tolist()


#: Width of the terminal the stage text is laid out for.
WIDTH = 100
#: Alarm sources computed once per cycle (known when the cycle is complete).
BATCH_SOURCES = ("mpca_t2", "mpca_spe", "mpca_cusum", "loo_rms")


def _joint_of_cycles(shares: np.ndarray, joints: list[int]) -> np.ndarray:
    """Per cycle, the joint whose own channels contribute most (0 where no channel has a joint)."""
    joint_ids = sorted({j for j in joints if j})
    if not joint_ids:
        return np.zeros(shares.shape[0], dtype=int)
    member = np.array([[j == jid for j in joints] for jid in joint_ids], dtype=float)
    return np.asarray(joint_ids)[(shares @ member.T).argmax(axis=1)]


def table_rows(rec: Any, mon: Any, rules: Any, t2_beyond: np.ndarray, spe_beyond: np.ndarray,
               alarms: list[dict], shares: np.ndarray, channels: list[str],
               joints: list[int], sample_time: float,
               batch: dict[str, np.ndarray] | None = None) -> list[dict[str, Any]]:
    """One row per cycle: points beyond 3 sigma in Xbar and R, violations per rule, alarms.

    ``alarm`` is the cycle's first alarm source, ``alarm_time_s`` the time (s from the cycle's
    start) it fired for a per-sample statistic, blank for a per-cycle (batch) one; ``top_joint``
    names the joint whose joint channels contribute most, on alarmed cycles only.
    """
    k = mon.xbar.shape[1]
    conditions = _labels(rec, "condition", "")
    faults = _labels(rec, "fault", "")
    seeds = _labels(rec, "seed", -1)
    xb = mon.xbar_beyond.sum(axis=-1)
    rb = mon.r_beyond.sum(axis=-1)
    counts = rules.counts(mon.flags)
    first: dict[int, dict[str, Any]] = {}
    for a in alarms:
        first.setdefault(a["cycle"], a)
    top = shares.argmax(axis=1)
    top_joint = _joint_of_cycles(shares, joints)
    rows = []
    for c in range(rec.n_cycles):
        row: dict[str, Any] = {"cycle": c, "condition": str(conditions[c]),
                               "fault": str(faults[c]), "seed": int(seeds[c])}
        for p in range(k):
            pre = f"pc{p + 1}." if k > 1 else ""
            row[f"{pre}xbar_beyond_3sigma"] = int(xb[c, p])
            row[f"{pre}r_beyond_3sigma"] = int(rb[c, p])
            for r in rules.rule_numbers:
                row[f"{pre}rule{r}"] = int(counts[r][c, p])
        row["t2_beyond"] = int(t2_beyond[c].sum())
        row["spe_beyond"] = int(spe_beyond[c].sum())
        if batch is not None:
            row["mpca_t2"] = round(float(batch["t2"][c]), 2)
            row["mpca_spe"] = round(float(batch["spe"][c]), 1)
            row["mpca_cusum"] = round(float(batch["cusum"][c]), 2)
        alarm = first.get(c)
        row["alarm"] = "" if alarm is None else str(alarm["source"])
        row["alarm_time_s"] = "" if alarm is None or alarm["source"] in BATCH_SOURCES else (
            round(alarm["sample"] * sample_time, 3))
        row["top_channel"] = channels[top[c]]
        row["top_joint"] = int(top_joint[c]) if alarm is not None and top_joint[c] else ""
        rows.append(row)
    return rows


def to_csv(rows: list[dict[str, Any]]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(rows[0]) if rows else ["cycle"])
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def _clip(text: str, width: int) -> str:
    return text if len(text) <= width else text[: width - 1] + "~"


def _fixed(head: list[str], body: list[list[str]], left: set[int]) -> list[str]:
    """Columns right-aligned (those in `left` left-aligned), widths from the cells."""
    width = [max(len(h), *(len(r[i]) for r in body)) if body else len(h)
             for i, h in enumerate(head)]

    def line(cells: list[str]) -> str:
        return " ".join(c.ljust(w) if i in left else c.rjust(w)
                        for i, (c, w) in enumerate(zip(cells, width, strict=True))).rstrip()

    return [line(head)] + [line(r) for r in body]


def _number(value: Any) -> str:
    return "" if value == "" else f"{value:g}" if isinstance(value, float) else str(value)


def to_text(rows: list[dict[str, Any]], limit: int = 40,
            limits: dict[str, float] | None = None) -> str:
    """The per-cycle rows (at most `limit`) as two tables within 100 columns and a legend.

    Table 1: the verdict per cycle (alarm, when, joint) and the T²/SPE statistics; table 2: the
    Xbar-R chart counts and Nelson-rule violations (one row per cycle and component).
    `limits` (mpca_t2, mpca_spe, cusum_h) are quoted in the legend.
    """
    if not rows:
        return "(no cycles)"
    shown = rows[:limit]
    batch = "mpca_t2" in shown[0]
    head = ["cycle", "condition", "fault", "alarm", "at (s)", "joint", "T2>lim", "SPE>lim"]
    if batch:
        head += ["MPCA-T2", "MPCA-SPE", "CUSUM"]
    body = []
    for r in shown:
        at = "" if not r["alarm"] else ("cycle" if r["alarm_time_s"] == "" else
                                        f"{r['alarm_time_s']:.2f}")
        cells = [str(r["cycle"]), r["condition"], r["fault"], r["alarm"] or "-", at,
                 str(r["top_joint"]), str(r["t2_beyond"]), str(r["spe_beyond"])]
        if batch:
            cells += [_number(r["mpca_t2"]), _number(r["mpca_spe"]), _number(r["mpca_cusum"])]
        body.append(cells)
    left = {1, 2, 3}  # condition, fault, alarm
    fixed = _fixed(head, [[c if i != 2 else "" for i, c in enumerate(b)] for b in body], left)
    room = max(5, WIDTH - len(fixed[0]) - 1)  # what the fault names may take
    body = [[_clip(c, room) if i in (1, 2) else c for i, c in enumerate(b)] for b in body]
    lines = ["Per cycle: alarm and T2/SPE statistics"] + _fixed(head, body, left)

    prefixes = sorted({k[: -len("xbar_beyond_3sigma")] for k in shown[0]
                       if k.endswith("xbar_beyond_3sigma")})
    rule_numbers = sorted({int(k.rsplit("rule", 1)[1]) for k in shown[0] if "rule" in k})
    head2 = ["cycle"] + (["PC"] if len(prefixes) > 1 else []) + ["Xbar>3s", "R>3s"]
    head2 += [f"R{n}" for n in rule_numbers]
    body2 = []
    for r in shown:
        for p, pre in enumerate(prefixes):
            cells = [str(r["cycle"])] + ([str(p + 1)] if len(prefixes) > 1 else [])
            cells += [str(r[f"{pre}xbar_beyond_3sigma"]), str(r[f"{pre}r_beyond_3sigma"])]
            body2.append(cells + [str(r[f"{pre}rule{n}"]) for n in rule_numbers])
    lines += ["", "Per cycle: Xbar-R chart points beyond 3 sigma and Nelson-rule violations"]
    lines += _fixed(head2, body2, set())
    if len(rows) > limit:
        lines.append(f"... {len(rows) - limit} more cycles in spc_table.csv")
    lines += [""] + legend(batch, rule_numbers, limits or {})
    return "\n".join(lines)


def legend(batch: bool, rule_numbers: list[int], limits: dict[str, float]) -> list[str]:
    """Each abbreviation of the two tables explained once, wrapped to 100 columns."""
    import textwrap

    def lim(key: str) -> str:
        return f" (limit {limits[key]:g})" if limits.get(key) is not None else ""

    rules = f"R{rule_numbers[0]}..R{rule_numbers[-1]}" if rule_numbers else "R<n>"
    parts = [
        "alarm: the cycle's first alarm (mpca_t2 / mpca_spe: multiway-PCA batch T2 / SPE beyond "
        "its limit; mpca_cusum: CUSUM beyond h; t2 / spe: too many samples beyond the "
        "per-sample limit; ruleN: too many Nelson rule N violations; - : no alarm)",
        "at (s): when the alarm fired, in seconds from the cycle's start; 'cycle': a per-cycle "
        "statistic, known when the cycle is complete",
        "joint: on alarmed cycles, the joint whose own channels contribute most (channels of no "
        "joint, such as the accelerometer, are left out)",
        "T2>lim, SPE>lim: samples beyond the per-sample Hotelling T2 and squared-prediction-"
        "error (SPE) limits",
    ]
    if batch:
        parts.append(f"MPCA-T2{lim('mpca_t2')}, MPCA-SPE{lim('mpca_spe')}: the cycle's "
                     "multiway-PCA T2 and SPE; CUSUM: cumulative sum of the batch SPE over the "
                     f"cycles{lim('cusum_h')}")
    parts.append(f"Xbar>3s, R>3s: Xbar and range-chart points beyond the 3-sigma limits; "
                 f"{rules}: violations of Nelson rules {', '.join(map(str, rule_numbers))} "
                 "(R1 is Xbar>3s)")
    out = ["Legend:"]
    for part in parts:
        out += textwrap.wrap(part, WIDTH, initial_indent="  ", subsequent_indent="    ",
                             break_on_hyphens=False)
    return out


def joint_attribution(shares: np.ndarray, joints: list[int], channels: list[str],
                      cycles: np.ndarray) -> tuple[int | None, list[dict[str, Any]]]:
    """Most responsible joint and top channels from contribution shares over `cycles`."""
    if cycles.size == 0:
        return None, []
    mean = shares[cycles].mean(axis=0)
    joint_ids = sorted({j for j in joints if j})
    per_joint = np.array([mean[[i for i, j in enumerate(joints) if j == jid]].sum()
                          for jid in joint_ids]) if joint_ids else np.empty(0)
    best = int(joint_ids[int(per_joint.argmax())]) if per_joint.size else None
    order = np.argsort(mean)[::-1][:3]
    return best, [{"channel": channels[i], "share": round(float(mean[i]), 4)} for i in order]


def verdict_line(n_alarmed: int, n_cycles: int, judge: str, sources: list[str],
                 joint: int | None, joint_channel: tuple[str, float] | None,
                 top: list[dict[str, Any]], joints_of: dict[str, int]) -> str:
    """The stage's first line: the verdict, the alarm sources and the responsible joint.

    The joint is named with its own top channel; a channel of no joint (the accelerometer)
    that contributes most is named separately.
    """
    head = "FAULT DETECTED" if n_alarmed else "No fault detected"
    text = f"{head}: {n_alarmed} of {n_cycles} cycles alarmed (judge {judge}"
    text += (f"; by {', '.join(sources)})" if sources else ")")
    if joint is None:
        return text
    text += f"; most responsible joint: {joint}"
    if joint_channel is not None:
        text += f" (its top channel {joint_channel[0]}, {100 * joint_channel[1]:.0f} %)"
    if top and not joints_of.get(top[0]["channel"]):
        text += (f"; largest single contribution: {top[0]['channel']} "
                 f"({100 * top[0]['share']:.0f} %, not a joint channel)")
    return text


def figures(rec: Any, model: Any, mon: Any, rules: Any, t2: np.ndarray, spe: np.ndarray,
            t2_beyond: np.ndarray, spe_beyond: np.ndarray, limit: int) -> dict[str, Any]:
    """Xbar and R charts per component (Figs. 11-12) and T² / SPE charts, violations marked."""
    if limit == 0 or rec.n_cycles == 0:
        return {}
    conditions = [str(c) for c in _labels(rec, "condition", "cycles")]
    cycles = pick_cycles(conditions, limit)
    dt = rec.sample_time
    n = model.chart.n
    g_time = (np.arange(mon.xbar.shape[2]) + n - 1) * dt
    chart = model.chart
    alarmed_rules = [r for r in rules.alarm_thresholds() if r != 1]
    files: dict[str, Any] = {}
    for p in range(mon.xbar.shape[1]):
        suffix = f"_pc{p + 1}" if mon.xbar.shape[1] > 1 else ""
        marks = {"rule 1 (beyond 3 sigma)": mon.flags[1][:, p]}
        if alarmed_rules:
            other = np.zeros_like(mon.flags[1][:, p])
            for r in alarmed_rules:
                other |= mon.flags[r][:, p]
            marks[f"rules {', '.join(map(str, alarmed_rules))}"] = other & ~mon.flags[1][:, p]
        # each cycle drawn against the reference's limits, shifted by how far its own centre
        # line had followed the drift (none with a fixed centre), so the marks match the limits
        shifted = mon.xbar[:, p] - (mon.center[:, p] - chart.center_[:, p])
        title = f"Xbar chart, PC{p + 1}, n={n}"
        if not np.array_equal(mon.center[:, p], np.broadcast_to(chart.center_[:, p],
                                                                mon.center[:, p].shape)):
            title += " (each cycle relative to its own centre line)"
        files[f"xbar_chart{suffix}.png"] = chart_figure(
            g_time, shifted, chart.center_[:, p], chart.ucl_[:, p], chart.lcl_[:, p],
            marks, cycles, conditions, title, "Xbar")
        files[f"r_chart{suffix}.png"] = chart_figure(
            g_time, mon.r[:, p], chart.rbar_[:, p], chart.r_ucl_[:, p], chart.r_lcl_[:, p],
            {"beyond R limits": mon.r_beyond[:, p]}, cycles, conditions,
            f"R chart, PC{p + 1}, n={n}", "R")
    s_time = np.arange(rec.n_samples) * dt
    files["t2_chart.png"] = chart_figure(
        s_time, np.maximum(t2, 1e-12), None, np.full(rec.n_samples, model.t2_spe.t2_limit_), None,
        {"beyond limit": t2_beyond}, cycles, conditions,
        f"Hotelling T2 (alpha={model.t2_spe.alpha})", "T2", log=True)
    files["spe_chart.png"] = chart_figure(
        s_time, np.maximum(spe, 1e-12), None, np.full(rec.n_samples, model.t2_spe.spe_limit_),
        None, {"beyond limit": spe_beyond}, cycles, conditions,
        f"SPE (Q) (alpha={model.t2_spe.alpha})", "SPE", log=True)
    return files


def build(*, rec: Any, model: Any, mon: Any, rules: Any, rule_flags: dict[str, np.ndarray],
          t2: np.ndarray, spe: np.ndarray, t2_beyond: np.ndarray, spe_beyond: np.ndarray,
          alarms: list[dict], other_alarms: list[dict], contributions: np.ndarray,
          settings: Any, segments: list[tuple[int, int]],
          batch: dict[str, np.ndarray] | None = None) -> dict[str, Any]:
    """The detect stage's return value: artifact, metrics, summary, files and text."""
    channels = list(model.preprocess.channel_names_)
    joints = list(model.preprocess.channel_joints_)
    dt = rec.sample_time
    rows = table_rows(rec, mon, rules, t2_beyond, spe_beyond, alarms, contributions, channels,
                      joints, dt, batch)
    alarmed = np.zeros(rec.n_cycles, dtype=bool)
    alarmed[[a["cycle"] for a in alarms]] = True
    cycles = np.flatnonzero(alarmed)
    joint, top = joint_attribution(contributions, joints, channels, cycles)
    sources: dict[str, int] = {}
    for src in {(a["cycle"], a["source"]) for a in alarms}:
        sources[src[1]] = sources.get(src[1], 0) + 1
    first = alarms[0] if alarms else None
    rule_means = {s: round(float(f.sum(axis=-1).mean()), 2) for s, f in rule_flags.items()}
    n_cyc = max(rec.n_cycles, 1)
    summary = {
        "fault_detected": bool(alarmed.any()),
        "judge": settings.judge,
        "n_cycles": rec.n_cycles,
        "alarmed_cycles": cycles.tolist(),
        "n_alarmed": int(cycles.size),
        "alarm_rate": round(float(cycles.size) / n_cyc, 4),
        "alarm_sources": dict(sorted(sources.items())),
        "first_alarm": None if first is None else {
            "cycle": first["cycle"], "source": first["source"], "segment": first["segment"],
            "time_s": round(first["sample"] * dt, 3)},
        "rule_counts_mean": rule_means,
        "rule_counts_max": {s: int(f.sum(axis=-1).max(initial=0)) for s, f in rule_flags.items()},
        "center_ewma": settings.center_ewma,
        "xbar_beyond_mean": round(float(mon.xbar_beyond.sum(axis=-1).mean()), 2),
        "r_beyond_mean": round(float(mon.r_beyond.sum(axis=-1).mean()), 2),
        "t2_beyond_mean": round(float(t2_beyond.sum(axis=-1).mean()), 2),
        "spe_beyond_mean": round(float(spe_beyond.sum(axis=-1).mean()), 2),
        "most_responsible_joint": joint,
        "top_channels": top,
        "segments": [list(s) for s in segments],
    }
    if batch is not None:
        mpca = model.mpca
        summary["mpca"] = {
            "n_components": int(mpca.n_components_),
            "explained_variance_ratio": round(float(mpca.explained_variance_ratio_), 4),
            "blocks": int(mpca.blocks),
            "t2_limit": round(float(mpca.t2_limit_), 4),
            "spe_limit": round(float(mpca.spe_limit_), 4),
            "t2_beyond_cycles": int(batch["t2_beyond"].sum()),
            "spe_beyond_cycles": int(batch["spe_beyond"].sum()),
            "beyond_cycles": int((batch["t2_beyond"] | batch["spe_beyond"]).sum()),
            "consecutive": int(settings.mpca_consecutive),
            "immediate_factor": settings.mpca_immediate_factor,
            "cusum_h": settings.mpca_cusum_h,
            "cusum_max": round(float(batch["cusum"].max(initial=0.0)), 4),
            "t2_max": round(float(batch["t2"].max(initial=0.0)), 4),
            "spe_max": round(float(batch["spe"].max(initial=0.0)), 4),
        }
    metrics = {
        "alarm_cycles": float(cycles.size),
        "alarm_rate": summary["alarm_rate"],
        "xbar_beyond_mean": summary["xbar_beyond_mean"],
        "r_beyond_mean": summary["r_beyond_mean"],
        "t2_beyond_mean": summary["t2_beyond_mean"],
        "spe_beyond_mean": summary["spe_beyond_mean"],
        **{f"{s.replace('.', '_')}_mean": v for s, v in rule_means.items()},
    }
    detection = {
        "channels": channels,
        "xbar": mon.xbar, "r": mon.r,
        "xbar_beyond_counts": mon.xbar_beyond.sum(axis=-1),
        "r_beyond_counts": mon.r_beyond.sum(axis=-1),
        "rule_counts": np.stack([f.sum(axis=-1) for f in mon.flags.values()], axis=-1),
        "rule_numbers": list(mon.flags),
        "t2": t2, "spe": spe,
        "t2_limit": float(model.t2_spe.t2_limit_), "spe_limit": float(model.t2_spe.spe_limit_),
        "contributions": contributions,
        **({} if batch is None else {
            "mpca_t2": batch["t2"], "mpca_spe": batch["spe"],
            "mpca_t2_limit": float(model.mpca.t2_limit_),
            "mpca_spe_limit": float(model.mpca.spe_limit_),
            "mpca_cusum": batch["cusum"],
            "mpca_contributions": batch["contributions"]}),
        "alarmed": alarmed,
        "alarms": alarms,
        "other_alarms": other_alarms,
        "table": rows,
        "summary": summary,
    }
    joint_channel = None
    if joint is not None:
        mean = contributions[cycles].mean(axis=0)
        own = max((i for i, j in enumerate(joints) if j == joint), key=lambda i: mean[i])
        joint_channel = (channels[own], float(mean[own]))
    verdict = verdict_line(int(cycles.size), rec.n_cycles, settings.judge, sorted(sources), joint,
                           joint_channel, top, dict(zip(channels, joints, strict=True)))
    limits = {} if batch is None else {"mpca_t2": round(float(model.mpca.t2_limit_), 2),
                                       "mpca_spe": round(float(model.mpca.spe_limit_), 1),
                                       "cusum_h": settings.mpca_cusum_h}
    files = {"spc_table.csv": to_csv(rows), "spc_table.json": {"rows": rows, "summary": summary}}
    files.update(figures(rec, model, mon, rules, t2, spe, t2_beyond, spe_beyond,
                         settings.plot_cycles))
    if batch is not None and settings.plot_cycles and rec.n_cycles:
        batch_alarmed = np.zeros(rec.n_cycles, dtype=bool)
        batch_alarmed[[a["cycle"] for a in alarms + other_alarms
                       if a["source"].startswith("mpca_")]] = True
        files["mpca_chart.png"] = batch_figure(
            batch["t2"], batch["spe"], (model.mpca.t2_limit_, model.mpca.spe_limit_),
            settings.mpca_immediate_factor, batch_alarmed, batch["cusum"], settings.mpca_cusum_h,
            [str(c) for c in _labels(rec, "condition", "cycles")])
    return {"spc_detection": detection, "metrics": metrics, "summary": summary, "files": files,
            "text": verdict + "\n\n" + to_text(rows, limits=limits)}
