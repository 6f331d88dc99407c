"""The First Priority Diagnostic Engine on a Recording: sensor check, repair, interval filter,
component-based reasoning, gripper-window suppression and the per-interval fault lists."""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag_fpde.interval_filter import IntervalFilter
from robodiag_fpde.reasoning import ComponentReasoner
from robodiag_fpde.sensors import PlausibilityCheck, cumulative_trapezoid
from robodiag_fpde.variables import (
    Kinematics,
    KinematicsPass,
    channel_of,
    ee_trajectory,
    kinematics_pass,
)

EE_SOURCES = ("auto", "measured", "model")


def check_recording(rec: Recording, bounds: dict[str, Any]) -> None:
    """DataError unless `rec` covers the planned motion of `bounds` sample for sample."""
    where = rec.meta.get("source", "recording")
    planned = int(np.asarray(bounds["t"]).shape[0])
    if rec.n_samples != planned:
        raise DataError(
            f"{where} has {rec.n_samples} samples per cycle but the planned motion (fpde_bounds) "
            f"has {planned}; record the same task, or rebuild the bounds for this task"
        )
    dt = float(bounds["sample_time"])
    if not abs(rec.sample_time - dt) <= 1e-6 * abs(dt):  # np.isclose(rtol=1e-6, atol=0)
        raise DataError(
            f"{where} is sampled every {rec.sample_time} s, the planned motion every {dt} s; "
            "resample the recording or rebuild the bounds"
        )


def _require(rec: Recording, names: list[str], purpose: str) -> None:
    missing = [n for n in names if not rec.has(n)]
    if missing:
        where = rec.meta.get("source", "recording")
        raise DataError(
            f"{where} lacks channel(s) {', '.join(missing)} needed for {purpose}; it has "
            f"{', '.join(rec.channel_names)}; record them or change fpde.ee_source"
        )


def _last_good(good: np.ndarray) -> np.ndarray:
    """Index of the last good sample at or before each sample (-1 if none): (C, S)."""
    idx = np.where(good, np.arange(good.shape[1])[None, :], -1)
    return np.maximum.accumulate(idx, axis=1)


def _smooth_derivative(x: np.ndarray, dt: float, half: int = 10) -> np.ndarray:
    pad = np.pad(x, ((0, 0), (half, half)), mode="edge")
    return (pad[:, 2 * half :] - pad[:, : -2 * half]) / (2 * half * dt)


def repair(
    pos: np.ndarray, vel: np.ndarray, bad_pos: np.ndarray, bad_vel: np.ndarray,
    des_pos: np.ndarray, des_vel: np.ndarray, dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Replace flagged samples of a position/velocity pair (C, S) from its healthy partner.

    A flagged position is the last healthy position plus the integral of a healthy velocity;
    a flagged velocity is the smoothed derivative of a healthy position; where both are
    flagged, the planned value is used and the sample is not judged (returned ignore masks).
    """
    pos_f = np.where(np.isfinite(pos), pos, des_pos)
    vel_f = np.where(np.isfinite(vel), vel, des_vel)
    last = _last_good(~bad_pos)
    integral = cumulative_trapezoid(vel_f, dt)
    anchor = np.take_along_axis(pos_f, np.maximum(last, 0), axis=1)
    anchored = anchor + integral - np.take_along_axis(integral, np.maximum(last, 0), axis=1)
    pos_rep = np.where(last >= 0, anchored, des_pos)
    deriv = _smooth_derivative(np.where(bad_pos, pos_rep, pos_f), dt)
    both = bad_pos & bad_vel
    new_pos = np.where(bad_pos & ~bad_vel, pos_rep, pos_f)
    new_vel = np.where(bad_vel & ~bad_pos, deriv, vel_f)
    new_pos = np.where(both, des_pos, new_pos)
    new_vel = np.where(both, des_vel, new_vel)
    return new_pos, new_vel, both, both


def suppressed_intervals(edges: np.ndarray, dt: float, windows: list) -> np.ndarray:
    """(N,) True for intervals overlapping a gripper-action window [t0, t1] (seconds)."""
    start, stop = edges[:-1] * dt, edges[1:] * dt
    out = np.zeros(len(start), dtype=bool)
    for w in windows:
        if len(w) != 2 or not float(w[0]) <= float(w[1]):
            raise ConfigError(f"fpde.gripper_windows: {list(w)} must be [start_s, end_s]")
        out |= (start < float(w[1])) & (stop > float(w[0]))
    return out


def run_fpde(
    rec: Recording,
    bounds: dict[str, Any],
    robot: Kinematics,
    interval_filter: IntervalFilter,
    reasoner: ComponentReasoner,
    sensor_check: PlausibilityCheck,
    ee_source: str = "auto",
    gripper_windows: list | None = None,
    isolation: str = "dynamic",
    residual_window: int = 25,
) -> dict[str, Any]:
    """Diagnose every cycle of `rec` against `bounds` (an ``fpde_bounds`` bundle).

    `isolation`: ``dynamic`` names the joint behind an orientation fault by its dynamic
    residual (needs a RobotModel and the bounds' healthy residual thresholds), ``kinematic``
    by the joints outside their bounds alone.
    """
    if ee_source not in EE_SOURCES:
        raise ConfigError(f"fpde.ee_source: '{ee_source}' is not one of {', '.join(EE_SOURCES)}")
    check_recording(rec, bounds)
    axes = tuple(bounds["axes"])
    n = int(len(bounds["link_lengths"]))
    name = getattr(robot, "name", None)
    if bounds.get("robot") not in (None, name):
        raise DataError(
            f"fpde_bounds were built for robot '{bounds['robot']}', the robot is '{name}'; "
            "rebuild the bounds for this robot"
        )
    if robot.n_joints != n:
        raise DataError(f"fpde_bounds are for {n} joints, the robot model has {robot.n_joints}")
    variables = list(bounds["variables"])
    a = len(axes)
    dt = float(bounds["sample_time"])
    notes: list[str] = []
    joint_ch = [channel_of(v) for v in variables[2 * a :]]
    _require(rec, joint_ch, "the joint reasoning")
    ee_ch = [channel_of(v) for v in variables[: 2 * a]]
    if ee_source == "measured":
        _require(rec, ee_ch, "the end-effector observation (fpde.ee_source=measured)")
    measured = ee_source != "model" and all(rec.has(c) for c in ee_ch)
    if not measured:
        why = ("fpde.ee_source=model" if ee_source == "model" else
               "no end-effector observation channels (" + ", ".join(ee_ch) + ")")
        notes.append(
            f"{why}: end-effector from joint sensors and nominal kinematics; link "
            "(translational) reasoning skipped"
        )
    first = 0 if measured else 2 * a
    channels = (ee_ch if measured else []) + joint_ch
    data = rec.select_channels(channels).data.astype(float, copy=False)  # (C, S, K), a copy
    desired = np.asarray(bounds["desired"])[:, first:]
    half = 0.5 * (np.asarray(bounds["upper"]) - np.asarray(bounds["lower"]))[:, first:]
    scale = np.maximum(half, 1e-9)
    kinds = (["ee_pos"] * a + ["ee_vel"] * a if measured else []) + ["q_fb"] * n + ["qd_fb"] * n
    k0 = 2 * a if measured else 0
    # joint position/velocity pairs only: a step of the observed end-effector is physical
    # (a link fault), so end-effector channels get the NaN, range and stuck checks alone
    pairs = [(k0 + i, k0 + n + i) for i in range(n)]
    sensor_check.fit(dt)
    interval_filter.fit(rec.n_samples)
    flags, reasons = sensor_check.check(data, kinds, desired, scale, pairs)

    ignore = np.zeros_like(flags)
    clean = data.copy()
    flagged = np.asarray(flags.any(axis=(0, 1)))  # (K,)
    for p, v in pairs:
        if not (flagged[p] or flagged[v]):
            continue
        cp, cv_, ip, iv = repair(
            data[:, :, p], data[:, :, v], flags[:, :, p], flags[:, :, v],
            desired[None, :, p], desired[None, :, v], dt,
        )
        clean[:, :, p], clean[:, :, v] = cp, cv_
        ignore[:, :, p], ignore[:, :, v] = ip, iv
    q, qd = clean[:, :, k0 : k0 + n], clean[:, :, k0 + n : k0 + 2 * n]
    frames = kinematics_pass(robot, q)  # of the joint sensors, for every step below
    if measured:
        bad_ee = flags[:, :, : 2 * a]
        if bad_ee.any():  # an implausible camera sample: the joint-sensor kinematics instead
            cyc = np.flatnonzero(bad_ee.any(axis=(1, 2)))
            fk = np.concatenate(ee_trajectory(robot, q[cyc], qd[cyc], axes,
                                              frames=frames.take(cyc)), axis=2)
            clean[cyc, :, : 2 * a] = np.where(bad_ee[cyc], fk, clean[cyc, :, : 2 * a])
        ee_pos, ee_vel = clean[:, :, :a], clean[:, :, a : 2 * a]
        if _camera_vs_encoders(robot, clean, flags, reasons, k0, n, axes, interval_filter,
                               reasoner.link_tolerance, frames):
            frames = kinematics_pass(robot, q)  # of the corrected encoders
        values, ign = clean, ignore
    else:
        ee_pos, ee_vel = ee_trajectory(robot, q, qd, axes, frames=frames)
        values = np.concatenate([ee_pos, ee_vel, q, qd], axis=2)
        ign = np.concatenate([np.zeros_like(ignore[:, :, : 2 * a]), ignore], axis=2)

    lower, upper = np.asarray(bounds["lower"]), np.asarray(bounds["upper"])
    edges = interval_filter.edges_
    windows = list(gripper_windows or []) + list(rec.meta.get("gripper_windows", []) or [])
    quiet = suppressed_intervals(edges, dt, windows)
    if quiet.any():
        notes.append(
            "gripper action: intervals " + ", ".join(str(j + 1) for j in np.flatnonzero(quiet))
            + " not judged"
        )
    filtered = interval_filter.apply(values, lower, upper, ign, skip=quiet)
    consistency = None
    if isolation == "dynamic":
        consistency = _consistency(bounds, robot, q, qd, filtered, interval_filter,
                                   residual_window, a, notes)
    reasoner.fit(robot, axes)
    found = reasoner.reason(
        filtered, interval_filter.index_, interval_filter.valid_, values,
        np.asarray(bounds["desired"]), 0.5 * (upper - lower), measured, consistency,
        frames=frames,
    )
    sensor = interval_filter.any_within(flags)  # (C, N, K)
    faults = fault_lists(found, sensor, channels, axes)
    return {
        "axes": list(axes),
        "variables": variables,
        "channels": channels,
        "sample_time": dt,
        "edges": edges,
        "ee_measured": measured,
        "suppressed": quiet,
        **filtered,
        **found,
        "sensor": sensor,
        "sensor_reasons": reasons,
        "faults": faults,
        "fault_detected": np.array([any(bool(f) for f in cyc) for cyc in faults], dtype=bool),
        "notes": notes,
        "values": values,
    }


def _camera_vs_encoders(
    robot: Kinematics, clean: np.ndarray, flags: np.ndarray, reasons: np.ndarray, k0: int,
    n: int, axes: tuple[str, ...], interval_filter: IntervalFilter, link_tolerance: float,
    frames: KinematicsPass,
) -> bool:
    """Flag and correct, in place, encoders the end-effector observation contradicts (the
    corrected encoder stays judged); True if any was. `frames`: those of the encoders."""
    from robodiag_fpde.redundancy import encoder_offsets
    from robodiag_fpde.sensors import REASONS

    a = len(axes)
    lengths = np.asarray(robot.link_lengths, dtype=float)
    index, valid = interval_filter.index_, interval_filter.valid_
    gate = 0.5 * link_tolerance * lengths[lengths > 0].min()
    q = clean[:, :, k0 : k0 + n]
    suspect, offset = encoder_offsets(robot, q, clean[:, :, :a], axes, index, valid, gate,
                                      frames=frames)
    bit = 1 << REASONS.index("camera")
    for c, j, i in np.argwhere(suspect):
        samples = index[j][valid[j]]
        flags[c, samples, k0 + i] = True
        reasons[c, k0 + i] |= bit
        clean[c, samples, k0 + i] += offset[c, j, i]
    return bool(suspect.any())


def _consistency(
    bounds: dict[str, Any], robot: Any, q: np.ndarray, qd: np.ndarray,
    filtered: dict[str, np.ndarray], interval_filter: IntervalFilter, window: int, a: int,
    notes: list[str],
) -> np.ndarray | None:
    """Per interval, each joint's largest dynamic residual over its threshold (C, N, n).

    Computed only for the intervals whose end-effector is faulty (the others stay 0), on their
    samples plus `window` samples either side.
    """
    from robodiag_fpde.dynamics import control_residual, has_dynamics

    if "residual_threshold" not in bounds or not has_dynamics(robot):
        notes.append(
            "dynamic isolation unavailable (no robot dynamics or no healthy residual "
            "thresholds in fpde_bounds): joints named by their bounds alone"
        )
        return None
    index, valid = interval_filter.index_, interval_filter.valid_
    out = np.zeros(filtered["faulty"].shape[:2] + (q.shape[-1],))
    cyc, itv = np.nonzero(filtered["faulty"][:, :, : 2 * a].any(axis=2))
    if cyc.size == 0:
        return out
    pad = int(window)
    span = np.arange(-pad, index.shape[1] + pad)
    samples = np.clip(index[itv, :1] + span[None, :], 0, q.shape[1] - 1)  # (M, L + 2 pad)
    core = np.zeros(samples.shape, dtype=bool)
    core[:, pad : pad + index.shape[1]] = valid[itv]
    q_cmd, qd_cmd, tau_ff = (np.asarray(bounds[k])[samples]
                              for k in ("plan_q", "plan_qd", "plan_tau_ff"))
    residual = control_residual(robot, q[cyc[:, None], samples], qd[cyc[:, None], samples],
                                q_cmd, qd_cmd, tau_ff, float(bounds["sample_time"]), window,
                                (bounds["gains_kp"], bounds["gains_kd"]))
    z = np.abs(residual) / np.asarray(bounds["residual_threshold"])
    out[cyc, itv] = np.where(core[..., None], z, 0.0).max(axis=1)
    return out


#: Keys of a run_fpde result that hold one entry per cycle.
PER_CYCLE = (
    "ratio", "faulty", "ci", "cv", "deviation", "ee_faulty", "joint", "joint_explains", "link",
    "link_estimate", "link_explains", "modelling", "sensor", "sensor_reasons", "faults",
    "fault_detected", "values",
)


def run_fpde_chunked(
    rec: Recording, *args: Any, chunk: int = 32, progress: Any = None, **kwargs: Any
) -> dict[str, Any]:
    """`run_fpde` over blocks of `chunk` cycles (bounded memory), results joined per cycle.

    `progress`: optional ``progress(items, total, description)`` wrapper (StageContext).
    """
    starts = range(0, max(rec.n_cycles, 1), chunk)
    if progress is not None and len(starts) > 1:
        starts = progress(starts, len(starts), "FPDE cycles")
    parts = [run_fpde(rec.select_cycles(slice(i, i + chunk)), *args, **kwargs) for i in starts]
    out = dict(parts[0])
    for key in PER_CYCLE:
        if isinstance(out[key], list):
            out[key] = [x for part in parts for x in part[key]]
        else:
            out[key] = np.concatenate([part[key] for part in parts], axis=0)
    out["notes"] = list(dict.fromkeys(n for part in parts for n in part["notes"]))
    return out


def modelling_names(axes: tuple[str, ...]) -> list[str]:
    """Names of modelling errors per end-effector variable: Mx, My, Mxv, Myv."""
    return [f"M{x}" for x in axes] + [f"M{x}v" for x in axes]


def fault_lists(
    found: dict[str, np.ndarray], sensor: np.ndarray, channels: list[str], axes: tuple[str, ...]
) -> list[list[list[str]]]:
    """Per cycle, per interval: the reported components (J, L, S:channel, M names)."""
    joint, link, model = found["joint"], found["link"], found["modelling"]
    mnames = modelling_names(axes)
    c, nint, n = joint.shape
    names = (
        [f"J{i + 1}" for i in range(n)] + [f"L{i + 1}" for i in range(n)]
        + [f"S:{ch}" for ch in channels] + mnames
    )
    table = np.concatenate([joint, link, sensor, model], axis=2)
    out: list[list[list[str]]] = [[[] for _ in range(nint)] for _ in range(c)]
    for ci, j, k in np.argwhere(table):
        out[ci][j].append(names[k])
    return out
