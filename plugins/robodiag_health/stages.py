"""Stages ``health.baseline`` and ``health.evaluate`` (paper 001 §3.3, Tables 7 and 8)."""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import DataError
from robodiag.recording import Recording
from robodiag.registry import create_from_config, stage
from robodiag_health.operations import evaluated_joints, joint_signals, segment_mask
from robodiag_health.settings import health_settings

BASELINE_KEYS = (
    "joints",
    "mask",
    "angle_error_mean",
    "angle_error_sigma",
    "torque_mean",
    "torque_sigma",
)


def _enough(rec: Recording, name: str, needed: int, key: str) -> None:
    if rec.n_cycles < needed:
        raise DataError(
            f"{name} has {rec.n_cycles} evaluation operations; health evaluation needs at least "
            f"{needed} (health.{key}); acquire more operations"
        )


def _check_settings(cfg: Any) -> None:
    """The health settings, judged before any stage runs."""
    health_settings(cfg.get("health"))


@stage(
    "health.baseline",
    needs={"eval_original": "recording"},
    makes={"health_baseline": "health_baseline"},
    config=("robot", "health"),
    check=_check_settings,
)
def baseline(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Per-sample mean and sigma of joint angle error and torque of the original operations."""
    settings = health_settings(cfg.get("health"))
    rec: Recording = inputs["eval_original"]
    _enough(rec, "eval_original", settings.min_original, "min_original")
    joints = evaluated_joints(rec, "eval_original")
    angle_error, torque = joint_signals(rec, joints, "eval_original")
    bundle = {
        "joints": np.asarray(joints, dtype=np.int64),
        "mask": segment_mask(rec, joints, "eval_original"),
        "angle_error_mean": angle_error.mean(axis=0),
        "angle_error_sigma": angle_error.std(axis=0, ddof=1),
        "torque_mean": torque.mean(axis=0),
        "torque_sigma": torque.std(axis=0, ddof=1),
        "n_original": rec.n_cycles,
        "n_samples": rec.n_samples,
    }
    return {
        "health_baseline": bundle,
        "metrics": {"n_original": float(rec.n_cycles)},
        "summary": {"health_baseline_operations": rec.n_cycles},
        "text": f"health baseline from {rec.n_cycles} original operations, joints "
        + ", ".join(map(str, joints)),
    }


def _check_baseline(base: dict) -> None:
    missing = [k for k in BASELINE_KEYS if k not in base]
    if missing:
        raise DataError(
            f"health_baseline lacks {', '.join(missing)}; recompute it with health.baseline "
            "(force=true)"
        )


def _current_means(
    rec: Recording, base: dict, joints: list[int]
) -> tuple[np.ndarray, np.ndarray]:
    found = evaluated_joints(rec, "eval_current")
    if found != joints or rec.n_samples != int(base["n_samples"]):
        raise DataError(
            f"eval_current (joints {found}, {rec.n_samples} samples) is not the operation of the "
            f"health baseline (joints {joints}, {int(base['n_samples'])} samples); evaluate with "
            "the same evaluation task or recompute the baseline"
        )
    if not np.array_equal(segment_mask(rec, joints, "eval_current"), np.asarray(base["mask"])):
        raise DataError(
            "eval_current's joint segments differ from the health baseline's; evaluate with the "
            "same evaluation task or recompute the baseline"
        )
    angle_error, torque = joint_signals(rec, joints, "eval_current")
    return angle_error.mean(axis=0), torque.mean(axis=0)


def health_text(result: dict[str, Any], level: str, alarm_level: float) -> str:
    """Verdict first, the indices per joint (Table 7 turned: one row per joint), a legend."""
    fault = result["fault_detected"]
    lines = [
        f"{'FAULT DETECTED' if fault else 'Healthy'}: RHI {result['rhi']:.3f} "
        f"({level.replace('_', ' ')}), {'below' if fault else 'at or above'} the alarm level "
        f"{alarm_level:g}; weakest joint {result['weakest_joint']}",
        f"RAEI {result['raei']:.4f} (joint {result['raei_joint']}), RTI {result['rti']:.4f} "
        f"(joint {result['rti_joint']})",
        "",
        "joint    JAEI     JTI  RHI of the joint",
    ]
    lines += [f"{j:>5} {a:7.4f} {t:7.4f} {r:17.3f}" for j, a, t, r in zip(
        result["joints"].tolist(), result["jaei"], result["jti"], result["joint_rhi"],
        strict=True)]
    legend = ("Legend: JAEI / JTI: joint angle error / torque index, the overlap (0-1, 1 = "
              "unchanged) of the current operations with the original ones; RAEI / RTI: robot "
              "angle error / torque index, the lowest over the joints; RHI: robot health index "
              "(fuzzy, from RAEI and RTI; 0.92 at most, lower is more aging); RHI of the joint: "
              "from that joint's own indices")
    lines += ["", *textwrap.wrap(legend, 100, subsequent_indent="  ", break_on_hyphens=False)]
    return "\n".join(lines)


def index_table(joints: list[int], jaei: np.ndarray, jti: np.ndarray) -> str:
    """Table 7 of paper 001 as CSV text: one row per index, one column per joint."""
    header = "index," + ",".join(f"joint_{j}" for j in joints)
    rows = [
        name + "," + ",".join(f"{v:.6g}" for v in values)
        for name, values in (("JAEI", jaei), ("JTI", jti))
    ]
    return "\n".join([header, *rows]) + "\n"


def rhi_level(fuzzy: Any, rhi: float) -> str:
    """The output set in which `rhi` has the highest membership (``good``, ``slight_aging``...)."""
    grades = [float(mf(np.asarray(rhi))) for mf in fuzzy.output_sets_]
    return fuzzy.output_sets_[int(np.argmax(grades))].label


@stage(
    "health.evaluate",
    needs={"eval_current": "recording", "health_baseline": "health_baseline"},
    makes={"health_result": "health_result"},
    config=("robot", "fuzzy", "health"),
    judges=True,
    check=_check_settings,
)
def evaluate(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """JAEI/JTI per joint, RAEI, RTI and the fuzzy robot health index RHI of the current robot."""
    settings = health_settings(cfg.get("health"))
    base: dict = inputs["health_baseline"]
    _check_baseline(base)
    rec: Recording = inputs["eval_current"]
    _enough(rec, "eval_current", settings.min_current, "min_current")
    joints = [int(j) for j in np.asarray(base["joints"])]
    angle_now, torque_now = _current_means(rec, base, joints)
    mask = np.asarray(base["mask"], bool)
    angle_index = create_from_config("index", settings.index, "health.index")
    torque_index = create_from_config("index", settings.index, "health.index")
    angle_index.fit(base["angle_error_mean"], base["angle_error_sigma"], mask)
    torque_index.fit(base["torque_mean"], base["torque_sigma"], mask)
    jaei = angle_index.index(angle_now, mask)
    jti = torque_index.index(torque_now, mask)
    fuzzy = create_from_config("fuzzy", cfg.fuzzy, "fuzzy").fit()
    raei, rti = float(jaei.min()), float(jti.min())
    rhi = float(fuzzy.evaluate(raei, rti))
    joint_rhi = np.asarray(fuzzy.evaluate(jaei, jti), float).reshape(-1)
    # the joint whose own indices give the lowest RHI; ties go to the lowest single index
    weakest = joints[int(np.lexsort((np.minimum(jaei, jti), joint_rhi))[0])]
    level = rhi_level(fuzzy, rhi)
    fault = rhi < settings.alarm_level
    result = {
        "joints": np.asarray(joints, dtype=np.int64),
        "jaei": jaei,
        "jti": jti,
        "joint_rhi": joint_rhi,
        "raei": raei,
        "rti": rti,
        "rhi": rhi,
        "rhi_level": level,
        "raei_joint": joints[int(np.argmin(jaei))],
        "rti_joint": joints[int(np.argmin(jti))],
        "weakest_joint": weakest,
        "alarm_level": settings.alarm_level,
        "fault_detected": bool(fault),
        "n_current": rec.n_cycles,
    }
    table = {
        "joints": joints,
        "JAEI": [float(v) for v in jaei],
        "JTI": [float(v) for v in jti],
        "joint_RHI": [float(v) for v in joint_rhi],
        "RAEI": raei,
        "RTI": rti,
        "RHI": rhi,
        "RHI_level": level,
        "weakest_joint": weakest,
    }
    csv = index_table(joints, jaei, jti)
    files: dict[str, Any] = {"health_indices.csv": csv, "health_indices.json": table}
    if settings.plots:
        from robodiag_health.plots import membership_functions, rhi_surface

        files["rhi_surface.png"] = rhi_surface(fuzzy, settings.surface_points, (raei, rti, rhi))
        files["membership_functions.png"] = membership_functions(fuzzy)
    metrics = {"rhi": rhi, "raei": raei, "rti": rti}
    metrics.update({f"jaei_j{j}": float(v) for j, v in zip(joints, jaei, strict=True)})
    metrics.update({f"jti_j{j}": float(v) for j, v in zip(joints, jti, strict=True)})
    text = health_text(result, level, settings.alarm_level)
    return {
        "health_result": result,
        "metrics": metrics,
        "summary": {
            "fault_detected": bool(fault),
            "rhi": rhi,
            "rhi_level": level,
            "raei": raei,
            "rti": rti,
            "weakest_joint": weakest,
        },
        "files": files,
        "text": text,
    }
