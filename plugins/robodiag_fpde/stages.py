"""FPDE stages: bounds (baseline), detect, report, evaluate (paper 000)."""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import DataError
from robodiag.recording import Recording
from robodiag.registry import stage
from robodiag_fpde.engine import run_fpde_chunked
from robodiag_fpde.evaluation import score
from robodiag_fpde.settings import FpdeSettings, build, fpde_settings


def _robot(cfg: Any) -> Any:
    from robodiag.robot.model import load_robot

    return load_robot(cfg.get("robot"))


def planned_motion(rec: Recording, n_joints: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time, commanded q and qd (samples, n) of the planned motion in a reference Recording."""
    names = [f"q_cmd_{i}" for i in range(1, n_joints + 1)]
    names += [f"qd_cmd_{i}" for i in range(1, n_joints + 1)]
    missing = [n for n in names if not rec.has(n)]
    if missing:
        raise DataError(
            f"{rec.meta.get('source', 'reference recording')} lacks the commanded trajectory "
            f"channel(s) {', '.join(missing)} that the FPDE bounds are built from"
        )
    if rec.n_cycles < 1:
        raise DataError("the reference recording has no cycle")
    cmd = rec.select_channels(names).data[0]
    if not np.isfinite(cmd).all():
        raise DataError("the commanded trajectory (q_cmd/qd_cmd) of the reference has NaN/inf")
    return rec.time, cmd[:, :n_joints], cmd[:, n_joints:]


def healthy_residuals(
    rec: Recording, bundle: dict[str, Any], robot: Any, settings: FpdeSettings
) -> list[str]:
    """Add per-joint dynamic residual thresholds from the healthy reference cycles."""
    from robodiag_fpde.dynamics import (
        control_residual,
        has_dynamics,
        plan_feedforward,
        residual_threshold,
    )

    if settings.isolation != "dynamic":
        return []
    n = robot.n_joints
    names = [f"q_fb_{i}" for i in range(1, n + 1)] + [f"qd_fb_{i}" for i in range(1, n + 1)]
    if not has_dynamics(robot) or not all(rec.has(c) for c in names):
        return ["no robot dynamics or no q_fb/qd_fb in the reference: dynamic isolation off"]
    data = rec.select_channels(names).data
    if not np.isfinite(data).all():
        raise DataError(
            f"{rec.meta.get('source', 'reference recording')}: NaN/inf in the joint feedback of "
            "the healthy reference cycles; re-acquire the reference"
        )
    q, qd = bundle["plan_q"], bundle["plan_qd"]
    bundle["plan_tau_ff"], bundle["gains_kp"], bundle["gains_kd"] = plan_feedforward(
        robot, q, qd, rec.sample_time
    )
    residual = control_residual(robot, data[..., :n], data[..., n:], q, qd,
                                bundle["plan_tau_ff"], rec.sample_time,
                                settings.residual_window,
                                (bundle["gains_kp"], bundle["gains_kd"]))
    bundle["residual_threshold"] = residual_threshold(residual, settings.residual_margin)
    return []


def bounds_bundle(gen: Any, sample_time: float, robot_name: str) -> dict[str, Any]:
    """The ``fpde_bounds`` artifact of a fitted bounds generator."""
    bundle = {
        "kind": gen.registered_name,
        "robot": robot_name,
        "axes": list(gen.axes_),
        "variables": list(gen.variables_),
        "sample_time": float(sample_time),
        "t": gen.t_,
        "desired": gen.desired_,
        "lower": gen.lower_,
        "upper": gen.upper_,
        "link_lengths": gen.link_lengths_,
    }
    for extra in ("tau_desired_", "tau_lower_", "tau_upper_"):
        if hasattr(gen, extra):
            bundle[extra.rstrip("_")] = getattr(gen, extra)
    return bundle


@stage(
    "fpde.bounds",
    needs={"reference": "recording"},
    makes={"fpde_bounds": "fpde_bounds"},
    config=("robot", "bounds", "fpde"),
)
def bounds_stage(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """FPDE bounds of the planned motion (kinematic or dynamic model): the tracked baseline."""
    settings = fpde_settings(cfg)
    robot = _robot(cfg)
    t, q, qd = planned_motion(inputs["reference"], robot.n_joints)
    gen = build("bounds", cfg.get("bounds"), "bounds")
    gen.fit(t, q, qd, robot, tuple(settings.axes))
    bundle = bounds_bundle(gen, inputs["reference"].sample_time, robot.name)
    bundle["plan_q"], bundle["plan_qd"] = q, qd
    notes = healthy_residuals(inputs["reference"], bundle, robot, settings)
    for note in notes:
        ctx.log(note)
    half = 0.5 * (gen.upper_ - gen.lower_)
    a = len(gen.axes_)
    metrics = {
        "ee_halfwidth_mean_m": float(half[:, :a].mean()),
        "joint_halfwidth_mean_rad": float(half[:, 2 * a : 2 * a + robot.n_joints].mean()),
    }
    text = (
        f"{gen.registered_name} bounds for {len(t)} samples, variables "
        f"{', '.join(gen.variables_)}; mean half-width end-effector "
        f"{metrics['ee_halfwidth_mean_m'] * 1000:.1f} mm"
    )
    return {"fpde_bounds": bundle, "metrics": metrics, "text": text,
            "summary": {"bounds": gen.registered_name}}


def detect_recording(
    rec: Recording, bounds: dict[str, Any], cfg: Any, ctx: StageContext | None = None,
    keep_values: bool = True,
) -> dict[str, Any]:
    """Run the configured FPDE on a Recording; the detection bundle plus per-cycle reactions.

    `keep_values`: keep the judged values (C, S, V) for the report's figures.
    """
    settings = fpde_settings(cfg)
    robot = _robot(cfg)
    filt = build("filter", cfg.get("filter"), "filter")
    reasoner = build("reasoner", settings.reasoner, "fpde.reasoner")
    sensor = build("sensor_check", settings.sensor_check, "fpde.sensor_check")
    policy = build("reaction", cfg.get("reaction"), "reaction").fit()
    if list(bounds["axes"]) != settings.axes:
        raise DataError(
            f"fpde_bounds were built for axes {list(bounds['axes'])}, fpde.axes is "
            f"{settings.axes}; rebuild the bounds (force=true) or set fpde.axes"
        )
    det = run_fpde_chunked(
        rec, bounds, robot, filt, reasoner, sensor, settings.ee_source,
        settings.gripper_windows, settings.isolation, settings.residual_window,
        progress=ctx.progress if ctx is not None else None,
    )
    if not keep_values:
        det.pop("values")
    det["reactions"] = [policy.decide(cyc) for cyc in det["faults"]]
    return det


def _components(det: dict[str, Any]) -> list[str]:
    return sorted({f for cyc in det["faults"] for interval in cyc for f in interval})


def _span(det: dict[str, Any], interval: int) -> str:
    """Interval `interval` (1-based) as its time span in seconds."""
    dt, edges = float(det["sample_time"]), np.asarray(det["edges"])
    return f"{edges[interval - 1] * dt:.2f}-{edges[interval] * dt:.2f} s"


def _detect_text(det: dict[str, Any], per_cycle: list[list[int]], found: list[str]) -> str:
    """Verdict first, then per cycle (at most 10) the faulty intervals with their spans."""
    from robodiag_fpde.table import describe

    n = len(per_cycle)
    faulty = sum(1 for ints in per_cycle if ints)
    lines = [f"FAULT DETECTED in {faulty} of {n} cycle(s): " + ", ".join(map(describe, found))
             if found else f"No fault detected in {n} cycle(s)"]
    for c, ints in enumerate(per_cycle[:10]):
        if not ints:
            lines.append(f"cycle {c}: no faulty interval")
            continue
        lines.append(
            f"cycle {c}: {len(ints)} faulty interval(s) of {len(det['faults'][c])}: "
            + "; ".join(f"{j} ({_span(det, j)}): {', '.join(det['faults'][c][j - 1])}"
                        for j in ints)
            + f"; action {det['reactions'][c]['action']}")
    if n > 10:
        lines.append(f"... {n - 10} more cycles")
    return "\n".join(lines)


def _check_detect(cfg: Any) -> None:
    """Before any stage: the filter, reasoner, sensor check and reaction settings."""
    settings = fpde_settings(cfg)
    build("filter", cfg.get("filter"), "filter")
    build("reasoner", settings.reasoner, "fpde.reasoner")
    build("sensor_check", settings.sensor_check, "fpde.sensor_check")
    build("reaction", cfg.get("reaction"), "reaction").fit()


@stage(
    "fpde.detect",
    needs={"recordings": "recording", "fpde_bounds": "fpde_bounds"},
    makes={"fpde_detection": "fpde_detection"},
    config=("robot", "filter", "fpde", "reaction"),
    judges=True,
    check=_check_detect,
)
def detect_stage(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Sensor check, interval filter and component-based reasoning on the recordings."""
    bounds = inputs["fpde_bounds"]
    det = detect_recording(inputs["recordings"], bounds, cfg, ctx)
    for note in det["notes"]:
        ctx.log(note)
    det.update(t=np.asarray(bounds["t"]), lower=np.asarray(bounds["lower"]),
               upper=np.asarray(bounds["upper"]), desired=np.asarray(bounds["desired"]),
               bounds_kind=bounds.get("kind", ""))
    per_cycle = [[j + 1 for j, f in enumerate(cyc) if f] for cyc in det["faults"]]
    found = _components(det)
    detected = bool(det["fault_detected"].any())
    text = _detect_text(det, per_cycle, found)
    return {
        "fpde_detection": det,
        "metrics": {
            "faulty_intervals": float(sum(len(x) for x in per_cycle)),
            "faulty_cycles": float(det["fault_detected"].sum()),
        },
        "summary": {
            "fault_detected": detected,
            "faulty_intervals": per_cycle[0] if len(per_cycle) == 1 else per_cycle,
            "components": found,
            "reaction": det["reactions"][0]["action"] if det["reactions"] else "none",
        },
        "text": text,
    }


@stage(
    "fpde.report",
    needs={"fpde_detection": "fpde_detection"},
    makes={"fpde_report": "fpde_report"},
    config=("fpde",),
)
def report_stage(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """The paper's Table 2 fault report (terminal, CSV, JSON), Figs 4-6 and the reaction."""
    from robodiag_fpde.table import columns, format_table, legend, table_rows, to_csv, to_json

    settings = fpde_settings(cfg)
    det = inputs["fpde_detection"]
    n_cycles = len(det["faults"])
    cycle = settings.report_cycle
    if cycle >= n_cycles:
        raise DataError(f"fpde.report_cycle={cycle} but the detection has {n_cycles} cycle(s)")
    cols = columns(list(det["axes"]))
    rows = table_rows(det, cycle)
    reaction = det["reactions"][cycle]
    react_line = (
        f"reaction: {reaction['action']} (interval {reaction['interval']}, "
        f"{_span(det, int(reaction['interval']))}, {', '.join(reaction['cause'])})"
        if reaction["action"] != "none" else "reaction: none"
    )
    notes = [f"note: {n}" for n in det.get("notes", [])]
    text = "\n".join(
        [react_line, f"FPDE fault report, cycle {cycle} ({det.get('bounds_kind', '')} bounds)",
         format_table(rows, cols), legend(list(det["axes"])), *notes]
    )
    report = to_json(det, list(det["reactions"]))
    files: dict[str, Any] = {"fpde_report.csv": to_csv(det), "fpde_report.json": report}
    if settings.plots:
        from robodiag_fpde.plots import end_effector_figure, joint_figure

        files["fpde_end_effector.png"] = end_effector_figure(det, cycle)
        files["fpde_joints.png"] = joint_figure(det, cycle, velocity=False)
        files["fpde_joint_speeds.png"] = joint_figure(det, cycle, velocity=True)
    return {
        "fpde_report": {"columns": cols, "rows": rows, "report": report},
        "files": files,
        "text": text,
        # the report's headline: what it reports, judged by fpde.detect
        "summary": {"fault_detected": bool(np.asarray(det["fault_detected"]).any()),
                    "faulty_intervals": [j + 1 for j, f in enumerate(det["faults"][cycle]) if f],
                    "reaction": reaction["action"]},
    }


def _by_fault_text(by_fault: dict[str, dict]) -> str:
    """Per fault kind: cycles, recall, isolation accuracy and false alarms, in fixed columns."""
    if not by_fault:
        return ""

    def score(value: float) -> str:
        return "-" if not np.isfinite(value) else f"{value:.3f}"

    name = max(len("fault"), *(len(k) for k in by_fault))
    lines = [f"{'fault':<{name}} cycles recall isolation false-alarm intervals"]
    lines += [f"{k:<{name}} {r['cycles']:>6} {score(r['recall']):>6} "
              f"{score(r['isolation_accuracy']):>9} {r['false_positive_intervals']:>22}"
              for k, r in by_fault.items()]
    lines.append("recall: share of the faulty intervals found; isolation: share of those found "
                 "with the right component; false-alarm intervals: intervals judged faulty "
                 "outside the fault; - : no faulty interval (healthy runs)")
    return "\n\n" + "\n".join(lines)


@stage(
    "fpde.evaluate",
    needs={"scenarios": "recording", "fpde_bounds": "fpde_bounds"},
    makes={"fpde_evaluation": "fpde_evaluation"},
    config=("robot", "filter", "fpde", "reaction"),
)
def evaluate_stage(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """FPDE over seeded random fault scenarios vs the twin's truth: precision, recall, isolation."""
    rec = inputs["scenarios"]
    if rec.n_cycles < 1:
        raise DataError("the scenarios recording has no cycle")
    det = detect_recording(rec, inputs["fpde_bounds"], cfg, ctx, keep_values=False)
    result = score(det["faults"], rec.truth, rec.truth_components, det["edges"],
                   rec.labels.get("fault"))
    keys = ("detection_precision", "detection_recall", "isolation_accuracy",
            "false_alarm_intervals", "false_alarm_runs", "fault_runs_detected")
    metrics = {k: float(result[k]) for k in keys}
    text = (
        f"{result['scenarios']} scenarios ({result['healthy_runs']} healthy): detection "
        f"precision {result['detection_precision']:.3f}, recall {result['detection_recall']:.3f}, "
        f"isolation accuracy {result['isolation_accuracy']:.3f}, false alarms on healthy runs "
        f"{result['false_alarm_intervals']} intervals in {result['false_alarm_runs']} runs"
    )
    text += _by_fault_text(result.get("by_fault", {}))
    return {
        "fpde_evaluation": result,
        "metrics": metrics,
        "summary": {"accuracy": metrics["isolation_accuracy"], **metrics},
        "files": {"fpde_evaluation.json": result},
        "text": text,
    }
