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


def table_rows(rec: Any, mon: Any, rules: Any, t2_beyond: np.ndarray, spe_beyond: np.ndarray,
               alarms: list[dict], shares: np.ndarray, channels: list[str],
               joints: list[int], sample_time: float,
               batch: dict[str, np.ndarray] | None = None) -> list[dict[str, Any]]:
    """One row per cycle: points beyond 3 sigma in Xbar and R, violations per rule, alarms."""
    k = mon.xbar.shape[1]
    conditions = _labels(rec, "condition", "")
    faults = _labels(rec, "fault", "")
    seeds = _labels(rec, "seed", -1)
    xb = mon.xbar_beyond.sum(axis=-1)
    rb = mon.r_beyond.sum(axis=-1)
    counts = rules.counts(mon.flags)
    first = {}
    for a in alarms:
        first.setdefault(a["cycle"], a)
    top = shares.argmax(axis=1)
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
        row["alarm"] = "" if alarm is None else (
            f"{alarm['source']}@{alarm['sample'] * sample_time:.2f}s"
        )
        row["top_channel"] = channels[top[c]]
        row["top_joint"] = joints[top[c]] or ""
        rows.append(row)
    return rows


def to_csv(rows: list[dict[str, Any]]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(rows[0]) if rows else ["cycle"])
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def to_text(rows: list[dict[str, Any]], limit: int = 40) -> str:
    """Fixed-width table of the per-cycle rows (at most `limit` rows)."""
    if not rows:
        return "(no cycles)"
    keys = [k for k in rows[0] if k not in ("seed", "top_channel")]
    head = {k: k.replace("_beyond_3sigma", ">3s").replace("_beyond", ">lim") for k in keys}
    width = {k: max(len(head[k]), *(len(str(r[k])) for r in rows[:limit])) for k in keys}
    lines = [" ".join(head[k].rjust(width[k]) for k in keys)]
    lines += [" ".join(str(r[k]).rjust(width[k]) for k in keys) for r in rows[:limit]]
    if len(rows) > limit:
        lines.append(f"... {len(rows) - limit} more cycles in spc_table.csv")
    return "\n".join(lines)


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
        files[f"xbar_chart{suffix}.png"] = chart_figure(
            g_time, mon.xbar[:, p], chart.center_[:, p], chart.ucl_[:, p], chart.lcl_[:, p],
            marks, cycles, conditions, f"Xbar chart, PC{p + 1}, n={n}", "Xbar")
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
    verdict = (f"{cycles.size} of {rec.n_cycles} cycles alarmed ({settings.judge}"
               + (f": {', '.join(sources)}" if sources else "") + ")")
    if joint is not None:
        verdict += f"; most responsible joint: {joint} ({top[0]['channel']})"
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
            "text": verdict + "\n" + to_text(rows)}
