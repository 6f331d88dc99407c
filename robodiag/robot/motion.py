"""Motion planner: a task config -> the desired joint trajectory (t, q, qd, qdd).

Task types (``task.type``):

- ``cartesian_waypoints`` (planar arms): end-effector waypoints ``[x, y, phi_deg]`` joined by
  straight lines with minimum-jerk timing, joint angles by closed-form IK (elbow ``up``/``down``).
- ``joint_waypoints``: joint-space waypoints (deg) joined by minimum-jerk moves, dwell between.
- ``joint_sweep``: the diagnostic/evaluation operation of paper 001: one joint at a time moves
  at constant speed out by ``amplitude_deg`` and back, the others locked at ``home_deg``;
  ``Trajectory.segments`` gives the sample range of each joint's part.

Timing: ``sample_time`` (s) and ``samples`` (or, for ``joint_sweep``, derived). Each move is
``move_times[k]`` seconds, followed by ``dwell`` seconds; ``start_dwell`` before the first; the
rest of the cycle holds the last waypoint.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robodiag.errors import ConfigError


@dataclass
class Trajectory:
    """Desired joint motion sampled at t (samples,); q, qd, qdd (samples, n)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    segments: dict[int, tuple[int, int]] = field(default_factory=dict)

    @property
    def sample_time(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0


def _plain(cfg: Any) -> dict[str, Any]:
    """The task as a plain dict without null entries (null = the key's default)."""
    from omegaconf import DictConfig, OmegaConf

    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_container(cfg, resolve=True)
    if not isinstance(cfg, Mapping):
        raise ConfigError("task must be a mapping with 'type'; choose e.g. task=delta_pick_place")
    return {k: v for k, v in cfg.items() if v is not None}


_COMMON = {"name", "type", "sample_time", "samples", "start_dwell", "move_times", "dwell"}
#: Keys each task type accepts.
TASK_KEYS = {
    "joint_waypoints": _COMMON | {"waypoints_deg"},
    "cartesian_waypoints": _COMMON | {"waypoints", "elbow"},
    "joint_sweep": {
        "name",
        "type",
        "sample_time",
        "joints",
        "home_deg",
        "amplitude_deg",
        "speed_deg_s",
        "ramp",
        "settle",
    },
}


def _positive(task: Mapping[str, Any], key: str, default: float | None = None) -> float:
    value = task.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise ConfigError(f"task.{key} must be a positive number, got {value!r}")
    return float(value)


def min_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk blend s(tau) on [0, 1] and its first two derivatives w.r.t. tau."""
    tau = np.clip(tau, 0.0, 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau)
    return s, ds, dds


def task_samples(task_cfg: Any) -> tuple[int, float]:
    """(samples, sample_time) of a cycle of the task."""
    task = _plain(task_cfg)
    dt = _positive(task, "sample_time")
    if task.get("type") == "joint_sweep":
        return _sweep_samples(task) * len(task.get("joints", [])), dt
    samples = task.get("samples")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise ConfigError(f"task.samples must be an integer >= 2, got {samples!r}")
    return samples, dt


def plan(robot: Any, task_cfg: Any, sample_time: float | None = None) -> Trajectory:
    """Desired trajectory of `task_cfg` for `robot`, sampled at `sample_time` (default the task's).

    The cycle lasts ``samples * task.sample_time``; a finer `sample_time` (the physics step)
    samples the same motion more densely.
    """
    task = _plain(task_cfg)
    samples, dt_task = task_samples(task)
    duration = samples * dt_task
    dt = dt_task if sample_time is None else float(sample_time)
    ratio = dt_task / dt
    if abs(ratio - round(ratio)) > 1e-9:
        raise ConfigError(f"task.sample_time {dt_task} is not a multiple of the step {dt}")
    t = np.arange(int(round(samples * ratio))) * dt
    kind = task.get("type")
    allowed = set().union(*TASK_KEYS.values())  # keys of other types are ignored
    if set(task) - allowed:
        raise ConfigError(
            f"unknown key(s) {sorted(set(task) - allowed)} in task '{task.get('name', kind)}'; "
            f"a {kind} task reads: {', '.join(sorted(TASK_KEYS.get(str(kind), allowed)))}"
        )
    if kind == "joint_waypoints":
        q, qd, qdd = _joint_waypoints(robot, task, t, duration)
        return Trajectory(t, q, qd, qdd)
    if kind == "cartesian_waypoints":
        return _cartesian(robot, task, t, duration)
    if kind == "joint_sweep":
        return _sweep(robot, task, t)
    raise ConfigError(
        f"unknown task.type {kind!r}; use cartesian_waypoints, joint_waypoints or joint_sweep"
    )


def _schedule(task: Mapping[str, Any], count: int, duration: float) -> list[tuple[float, float]]:
    """(start, length) of each of `count` moves."""
    moves = task.get("move_times")
    if not isinstance(moves, (list, tuple)) or len(moves) != count:
        raise ConfigError(
            f"task.move_times must list {count} durations (one per move), got {moves!r}"
        )
    dwell = float(task.get("dwell", 0.0))
    start = float(task.get("start_dwell", 0.0))
    out = []
    for k, length in enumerate(moves):
        if not isinstance(length, (int, float)) or length <= 0:
            raise ConfigError(f"task.move_times[{k}] must be > 0 s, got {length!r}")
        out.append((start, float(length)))
        start += float(length) + dwell
    if out[-1][0] + out[-1][1] > duration + 1e-9:
        raise ConfigError(
            f"task moves end at {out[-1][0] + out[-1][1]:.3f} s, after the cycle "
            f"({duration:.3f} s); shorten move_times/dwell or raise samples"
        )
    return out


def _blend_path(points: np.ndarray, sched: list[tuple[float, float]], t: np.ndarray):
    """Piecewise min-jerk path through `points` (k+1, d) on schedule; value, rate, acceleration.

    Move k sets the value from its start on and the rate and acceleration during it, a later
    move overriding an earlier one; each move's blend is evaluated on the samples it has the
    last word on only.
    """
    x = np.broadcast_to(points[0], (len(t), points.shape[1])).copy()
    v = np.zeros(x.shape)
    a = np.zeros(x.shape)
    value_of = np.full(len(t), -1)  # the move that sets each sample's value (-1: none)
    rate_of = np.full(len(t), -1)  # the move that sets its rate and acceleration
    for k, (start, length) in enumerate(sched):
        after = t >= start
        value_of[after] = k
        rate_of[after & (t <= start + length)] = k
    for k, (start, length) in enumerate(sched):
        rows = np.flatnonzero((value_of == k) | (rate_of == k))
        if not len(rows):
            continue
        delta = points[k + 1] - points[k]
        s, ds, dds = min_jerk((t[rows] - start) / length)
        sets = _where(rows, value_of[rows] == k)
        x[sets[0]] = points[k] + s[sets[1], None] * delta
        inside = _where(rows, rate_of[rows] == k)
        v[inside[0]] = ds[inside[1], None] * delta / length
        a[inside[0]] = dds[inside[1], None] * delta / length**2
    return x, v, a


def _where(rows: np.ndarray, mask: np.ndarray) -> tuple[Any, Any]:
    """(rows, positions in `rows`) selected by `mask`, as slices when they are one run."""
    picked = np.flatnonzero(mask)
    if len(picked) and picked[-1] - picked[0] + 1 == len(picked):
        first, last = rows[picked[0]], rows[picked[-1]]
        if last - first == picked[-1] - picked[0]:
            return slice(first, last + 1), slice(picked[0], picked[-1] + 1)
    return rows[picked], picked


def _joint_waypoints(robot: Any, task: Mapping[str, Any], t: np.ndarray, duration: float):
    pts = np.radians(np.asarray(task.get("waypoints_deg", []), dtype=float))
    if pts.ndim != 2 or pts.shape[1] != robot.n_joints or len(pts) < 2:
        raise ConfigError(
            f"task.waypoints_deg must be >= 2 rows of {robot.n_joints} joint angles (deg)"
        )
    lims = robot.limits
    if np.any(pts < lims[:, 0]) or np.any(pts > lims[:, 1]):
        raise ConfigError(f"task.waypoints_deg leave the joint limits of robot '{robot.name}'")
    return _blend_path(pts, _schedule(task, len(pts) - 1, duration), t)


def _planar_ik(robot: Any, pose: np.ndarray, elbow_up: bool) -> np.ndarray:
    """Closed-form IK of a planar 3R arm for poses (samples, 3): x, y, phi (rad)."""
    l1, l2, l3 = robot.link_lengths
    base = robot.chain.joints[0].offset
    wx = pose[:, 0] - base[0] - l3 * np.cos(pose[:, 2])
    wy = pose[:, 1] - base[1] - l3 * np.sin(pose[:, 2])
    c2 = (wx**2 + wy**2 - l1**2 - l2**2) / (2 * l1 * l2)
    if np.any(np.abs(c2) > 1 + 1e-12):
        worst = int(np.argmax(np.abs(c2)))
        raise ConfigError(
            f"task waypoint path is out of reach of robot '{robot.name}' at sample {worst} "
            f"(x={pose[worst, 0]:.3f}, y={pose[worst, 1]:.3f}); move the waypoints closer"
        )
    q2 = np.arccos(np.clip(c2, -1, 1)) * (1.0 if elbow_up else -1.0)
    q1 = np.arctan2(wy, wx) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.stack([q1, q2, pose[:, 2] - q1 - q2], axis=1)


def _cartesian(robot: Any, task: Mapping[str, Any], t: np.ndarray, duration: float) -> Trajectory:
    if not robot.planar or robot.n_joints != 3:
        raise ConfigError("task type cartesian_waypoints needs a planar 3-joint robot")
    pts = np.asarray(task.get("waypoints", []), dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
        raise ConfigError("task.waypoints must be >= 2 rows of [x, y, phi_deg]")
    pts = pts.copy()
    pts[:, 2] = np.radians(pts[:, 2])
    pose, rate, _ = _blend_path(pts, _schedule(task, len(pts) - 1, duration), t)
    q = _planar_ik(robot, pose, str(task.get("elbow", "up")) == "up")
    q = np.unwrap(q, axis=0)
    # joint rates from the task-space Jacobian; accelerations by differentiating them
    n = robot.n_joints
    jac = np.zeros((len(t), 3, n))
    for k in range(n):
        unit = np.zeros(n)
        unit[k] = 1.0
        jac[:, :2, k] = robot.ee_velocity(q, unit)[:, :2]
        jac[:, 2, k] = 1.0
    qd = np.linalg.solve(jac, rate[:, :, None])[:, :, 0]
    dt = float(t[1] - t[0])
    qdd = np.gradient(qd, dt, axis=0, edge_order=2)
    return Trajectory(t, q, qd, qdd)


def _sweep_samples(task: Mapping[str, Any]) -> int:
    """Task samples of one joint's part: settle, out, back, settle (rounded up)."""
    amplitude = _positive(task, "amplitude_deg")
    speed = _positive(task, "speed_deg_s")
    ramp = _positive(task, "ramp", 0.1)
    settle = float(task.get("settle", 0.2))
    move = amplitude / speed + ramp
    return math.ceil((2 * settle + 2 * move) / _positive(task, "sample_time") - 1e-9)


def _constant_speed_move(distance: float, length: float, ramp: float, tau: np.ndarray):
    """Move of `distance` in `length` s with smooth ramps of `ramp` s, at times tau (s)."""
    v = distance / (length - ramp)
    u = np.clip(tau / ramp, 0, 1)
    w = np.clip((length - tau) / ramp, 0, 1)
    area = lambda x: ramp * (2.5 * x**4 - 3 * x**5 + x**6)  # noqa: E731  ∫ min-jerk
    s_u, _, ds_u = min_jerk(u)
    s_w, _, ds_w = min_jerk(w)
    pos = np.where(
        tau < ramp,
        v * area(u),
        np.where(tau > length - ramp, distance - v * area(w), v * ramp / 2 + v * (tau - ramp)),
    )
    vel = v * np.minimum(s_u, s_w)
    acc = np.where(
        tau < ramp, v / ramp * ds_u, np.where(tau > length - ramp, -v / ramp * ds_w, 0.0)
    )
    pos = np.where(tau >= length, distance, np.where(tau <= 0, 0.0, pos))
    inside = (tau > 0) & (tau < length)
    return pos, np.where(inside, vel, 0.0), np.where(inside, acc, 0.0)


def _sweep(robot: Any, task: Mapping[str, Any], t: np.ndarray) -> Trajectory:
    joints = task.get("joints", [])
    if not joints:
        raise ConfigError("task.joints (joint_sweep) must list the joints to sweep, e.g. [1, 2, 3]")
    home = np.radians(np.asarray(task.get("home_deg", [0.0] * robot.n_joints), dtype=float))
    if home.shape != (robot.n_joints,):
        raise ConfigError(f"task.home_deg must list {robot.n_joints} angles")
    amplitude = math.radians(_positive(task, "amplitude_deg"))
    speed = math.radians(_positive(task, "speed_deg_s"))
    ramp = _positive(task, "ramp", 0.1)
    settle = float(task.get("settle", 0.2))
    move = amplitude / speed + ramp
    per_samples = _sweep_samples(task)
    per_joint = per_samples * float(task["sample_time"])
    n = robot.n_joints
    q = np.broadcast_to(home, (len(t), n)).copy()
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    segments: dict[int, tuple[int, int]] = {}
    for k, joint in enumerate(joints):
        j = robot.check_joint(joint, f"task.joints[{k}]")
        start = k * per_joint + settle
        out = _constant_speed_move(amplitude, move, ramp, t - start)
        back = _constant_speed_move(-amplitude, move, ramp, t - start - move)
        q[:, j] += out[0] + back[0]
        qd[:, j] += out[1] + back[1]
        qdd[:, j] += out[2] + back[2]
        segments[int(joint)] = (k * per_samples, (k + 1) * per_samples)
    lims = robot.limits
    if np.any(q < lims[:, 0]) or np.any(q > lims[:, 1]):
        raise ConfigError(f"task joint sweep leaves the joint limits of robot '{robot.name}'")
    return Trajectory(t, q, qd, qdd, segments)
