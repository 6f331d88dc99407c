"""What spc.baseline stores of the reference's motion, and what spc.detect does with it.

At the baseline: the reference cycles aligned among themselves, their mean motion, duration
and (for few references) their aligned joint torques. At detect: the recordings aligned to
that motion, the cycles whose motion differs set aside (not judged), and for few references
the leave-one-out judge ``loo_rms`` (robodiag_spc.few).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robodiag.errors import DataError
from robodiag.recording import Recording
from robodiag_spc import align, few

#: Largest shift (s) searched when aligning a cycle to the reference's motion.
MAX_SHIFT_S = 0.05
#: Reference cycles whose aligned torques the baseline keeps for the leave-one-out judge.
MAX_STORED_REFERENCES = 50


def reference_bundle(ref: Recording) -> tuple[Recording, dict[str, Any]]:
    """The reference aligned among itself and the ``motion`` part of the baseline bundle."""
    kind = align.motion_kind(ref)
    if kind is None:
        return ref, {}
    max_shift = int(round(MAX_SHIFT_S / ref.sample_time))
    aligned, target = align.reference_motion(ref, kind, max_shift)
    bundle: dict[str, Any] = {
        "kind": kind, "target": target, "max_shift": max_shift,
        "duration_s": float(np.median(align.durations(ref))),
        "runs": np.asarray(ref.labels.get("run", np.arange(ref.n_cycles))).astype(str),
        "source": str(ref.meta.get("source", "")),
    }
    torque = [c for c in ref.of_kind(few.TORQUE_KINDS[0]) if c.joint]
    if torque and ref.n_cycles <= MAX_STORED_REFERENCES:
        bundle["torque"] = aligned.data[:, :, [ref.index(c.name) for c in torque]]
        bundle["torque_channels"] = [c.name for c in torque]
        bundle["torque_joints"] = [int(c.joint) for c in torque if c.joint]
    return aligned, bundle


@dataclass
class Comparison:
    """The recordings aligned, the motion check and the shifts."""

    rec: Recording
    check: align.MotionCheck | None
    shifts: np.ndarray
    scales: np.ndarray | None = None  # time scales of the bounded warp (None: off)
    warp: float = 0.0

    def differs(self) -> np.ndarray:
        if self.check is None:
            return np.zeros(self.rec.n_cycles, dtype=bool)
        return self.check.differs


def compare(rec: Recording, motion: dict[str, Any] | None, settings: Any) -> Comparison:
    """Align `rec` to the reference's motion and check it; DataError if no cycle matches."""
    if not motion or not rec.of_kind(str(motion["kind"])):
        return Comparison(rec, None, np.zeros(rec.n_cycles, dtype=np.int64))
    kind, target = str(motion["kind"]), np.asarray(motion["target"], dtype=np.float64)
    warp = float(getattr(settings, "motion_warp", 0.0) or 0.0)
    scales = None
    if warp > 0:
        aligned, shifts, scales = align.warp_align(rec, target, kind, int(motion["max_shift"]),
                                                   warp)
    else:
        aligned, shifts = align.align(rec, target, kind, int(motion["max_shift"]))
    check = align.check_motion(aligned, target, kind, float(motion["duration_s"]),
                               settings.motion_duration_tolerance, settings.motion_path_tolerance,
                               scales)
    if check.differs.all():
        first = int(np.flatnonzero(check.differs)[0])
        raise DataError(
            f"{rec.meta.get('source', 'recording')}: no cycle follows the reference's motion "
            f"(cycle {first}: {check.reasons[first]}); motion differs from the reference: "
            "record a reference of this motion and rebuild the baseline"
            + (f" (or allow more time warp than spc.motion_warp={warp:g})" if warp > 0 else "")
        )
    return Comparison(aligned, check, shifts, scales, warp)


def same_as(rec: Recording, motion: dict[str, Any]) -> np.ndarray:
    """Per recording cycle, the reference cycle it is (same source and run), else -1."""
    runs = [str(r) for r in np.asarray(motion.get("runs", []))]
    out = np.full(rec.n_cycles, -1, dtype=np.int64)
    if str(rec.meta.get("source", "")) != str(motion.get("source", "")) or "run" not in rec.labels:
        return out
    index = {r: i for i, r in enumerate(runs)}
    for c, r in enumerate(np.asarray(rec.labels["run"]).astype(str).tolist()):
        out[c] = index.get(r, -1)
    return out


def few_judge(rec: Recording, motion: dict[str, Any] | None, n_reference: int,
              settings: Any) -> tuple[str, dict[str, np.ndarray] | None]:
    """(why, result): the leave-one-out judgement when references are few, else (why, None)."""
    if settings.judge != "loo_rms" and n_reference >= settings.few_references:
        return "", None
    if not motion or "torque" not in motion:
        return (f"{n_reference} reference cycles, but no joint torque (tau_fb) channels for "
                f"judge loo_rms; judge {settings.judge} kept"), None
    names = [str(n) for n in motion["torque_channels"]]
    missing = [n for n in names if not rec.has(n)]
    if missing:
        raise DataError(f"{rec.meta.get('source', 'recording')} lacks {', '.join(missing)}, "
                        "the torque channels of the baseline's leave-one-out judge")
    ref = np.asarray(motion["torque"], dtype=np.float64)
    cycles = rec.data[:, :, [rec.index(n) for n in names]]
    result = few.judge(ref, cycles, same_as(rec, motion), settings.loo_factor)
    result["joints"] = np.asarray(motion["torque_joints"], dtype=np.int64)
    why = (f"judge loo_rms: {n_reference} reference cycles "
           + (f"< spc.few_references={settings.few_references}" if settings.judge != "loo_rms"
              else "(spc.judge=loo_rms)")
           + f"; limits: {settings.loo_factor:g} x the largest leave-one-out per-joint RMS of "
           "the aligned torque residual (no false-alarm rate from so few references)")
    return why, result


def loo_contributions(result: dict[str, np.ndarray], channel_joints: list[int],
                      channel_names: list[str]) -> np.ndarray:
    """(cycles, channels) shares for the report: each joint's ratio on its torque channel."""
    ratio = result["ratio"]
    joints = result["joints"].tolist()
    out = np.zeros((ratio.shape[0], len(channel_joints)))
    torque = [k for k, n in enumerate(channel_names) if n.startswith("tau_")]
    for k, j in enumerate(channel_joints):
        if j in joints and (k in torque or not torque):
            out[:, k] = ratio[:, joints.index(j)]
    total = out.sum(axis=1, keepdims=True)
    return np.divide(out, total, out=np.zeros_like(out), where=total > 0)


def loo_alarms(result: dict[str, np.ndarray], n_samples: int) -> list[dict[str, Any]]:
    alarms = few.alarms(result, n_samples)
    joints = result["joints"].tolist()
    for a in alarms:  # few.alarms names joints by column; name them by joint number
        col = int(np.argmax(result["ratio"][a["cycle"]]))
        a["joint"] = int(joints[col])
        a["why"] = a["why"].replace(f"joint {col + 1} ", f"joint {joints[col]} ", 1)
    return alarms


def loo_summary(result: dict[str, np.ndarray], rec: Recording) -> list[dict[str, Any]]:
    """Per cycle: the largest ratio, its joint, statistic and limit (the stated margin)."""
    out = []
    joints = result["joints"].tolist()
    for c in range(rec.n_cycles):
        k = int(np.argmax(result["ratio"][c]))
        out.append({"cycle": c, "joint": int(joints[k]),
                    "rms": round(float(result["stat"][c, k]), 4),
                    "limit": round(float(result["limit"][c, k]), 4),
                    "ratio": round(float(result["ratio"][c, k]), 3)})
    return out


def add_comparison(result: dict[str, Any], rec: Recording, comparison: Comparison, why: str,
                   loo: dict[str, np.ndarray] | None) -> None:
    """Motion check, alignment and the judge's reason into the detect stage's result."""
    summary = result["summary"]
    lines = []
    if why:
        summary["judge_reason"] = why
        lines.append(why)
    if comparison.check is not None:
        differs = comparison.check.summary(rec)
        summary["motion_differs"] = differs
        summary["aligned_shift_samples"] = comparison.shifts.tolist()
        if comparison.scales is not None:
            summary["aligned_time_scale"] = [round(float(a), 4) for a in comparison.scales]
            lines.append(f"cycles aligned by a time warp within ±{100 * comparison.warp:g} % "
                         f"(spc.motion_warp): scales {min(comparison.scales):.3f}.."
                         f"{max(comparison.scales):.3f}")
        if differs:
            lines.append(f"{len(differs)} of {rec.n_cycles} cycle(s) not judged: motion differs "
                         "from the reference")
            lines += [f"  cycle {d['cycle']} ({d['run']}): {d['why']}" for d in differs[:10]]
            if len(differs) > 10:
                lines.append(f"  ... and {len(differs) - 10} more (summary.json motion_differs)")
    if loo is not None:
        summary["loo_rms"] = loo_summary(loo, rec)
        worst = max(summary["loo_rms"], key=lambda r: r["ratio"])
        lines.append(f"largest residual: cycle {worst['cycle']}, joint {worst['joint']}, RMS "
                     f"{worst['rms']:.3g} against its limit {worst['limit']:.3g} "
                     f"({worst['ratio']:.2f}x)")
    if lines:
        verdict, _, rest = result["text"].partition("\n")
        result["text"] = "\n".join([verdict, *lines]) + ("\n" + rest if rest else "")
    result["spc_detection"]["summary"] = summary


def check_group_size(ref: Recording, chart: Any) -> None:
    """DataError if the reference cycles are shorter than the Xbar-R chart's group size."""
    n = chart.get("n") if hasattr(chart, "get") else None
    if isinstance(n, int) and ref.n_samples < n:
        raise DataError(
            f"{ref.meta.get('source', 'reference')}: cycles of {ref.n_samples} samples "
            f"({ref.n_samples * ref.sample_time:.3g} s) are shorter than the chart's group size "
            f"chart.n={n}; cut longer cycles (data.cycles.min_length) or lower chart.n"
        )


def built_from(ref: Recording, model: Any) -> str:
    """Which SPC channels the baseline built, per joint, and which inputs stood in."""
    kinds = sorted({n.rsplit("_", 1)[0] for n, j in zip(model.preprocess.channel_names_,
                                                       model.preprocess.channel_joints_,
                                                       strict=True) if j})
    joints = sorted({int(j) for j in model.preprocess.channel_joints_ if j})
    text = f"charts built from {', '.join(kinds)} of joints {', '.join(map(str, joints))}"
    stand = ref.meta.get("stand_ins") or {}
    if stand:
        text += " (stand-ins: " + ", ".join(f"{k} = {v}" for k, v in stand.items()) + ")"
    return text
