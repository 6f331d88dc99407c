"""Synthetic data shared by the FPDE tests (a support module, not a test module): a planar 3R
arm (the Beagle 2 arm, links summing to 1 m) with hand-written kinematics, a minimum-jerk motion
and recordings with hand-injected faults. tests/test_fpde_synthetic.py checks them."""

from __future__ import annotations

import numpy as np

from robodiag.recording import ChannelSpec, Recording, make_labels

LENGTHS = np.array([0.40, 0.35, 0.25])
REPEATABILITY = np.deg2rad([1.10422, 0.637987, 0.756872])
DT = 0.001
SAMPLES = 5000


class PlanarArm:
    """Planar 3R forward kinematics written independently of robodiag.robot."""

    n_joints = 3
    planar = True
    name = "planar3r"

    def __init__(self, lengths: np.ndarray = LENGTHS) -> None:
        self.link_lengths = np.asarray(lengths, dtype=float)
        self.repeatability = REPEATABILITY.copy()

    def ee_position(self, q: np.ndarray, lengths: np.ndarray | None = None) -> np.ndarray:
        lengths = self.link_lengths if lengths is None else np.asarray(lengths, dtype=float)
        theta = np.cumsum(q, axis=-1)
        x = (lengths * np.cos(theta)).sum(axis=-1)
        y = (lengths * np.sin(theta)).sum(axis=-1)
        return np.stack([x, y, np.zeros_like(x)], axis=-1)

    def ee_velocity(self, q, qd, lengths=None) -> np.ndarray:
        lengths = self.link_lengths if lengths is None else np.asarray(lengths, dtype=float)
        theta = np.cumsum(q, axis=-1)
        w = np.cumsum(qd, axis=-1)
        vx = -(lengths * w * np.sin(theta)).sum(axis=-1)
        vy = (lengths * w * np.cos(theta)).sum(axis=-1)
        return np.stack([vx, vy, np.zeros_like(vx)], axis=-1)


def beagle2_model():
    """The Beagle 2 RobotModel of conf/robot/beagle2.yaml (with dynamics)."""
    from omegaconf import OmegaConf

    from robodiag.robot.model import load_robot
    from robodiag.testing import config_file

    return load_robot(OmegaConf.load(config_file("robot", "beagle2")).robot)


def motion(samples: int = SAMPLES, dt: float = DT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk joint motion: t (S,), q, qd (S, 3); the arm stays in the first quadrant."""
    t = np.arange(samples) * dt
    tau = t / t[-1]
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / t[-1]
    q0, q1 = np.array([0.3, 0.9, -0.6]), np.array([1.2, 0.3, 0.5])
    return t, q0 + s[:, None] * (q1 - q0), ds[:, None] * (q1 - q0)


def bump(t: np.ndarray, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    """A sin^2 bump of unit height on [t0, t1] and its time derivative."""
    inside = (t >= t0) & (t <= t1)
    phase = np.pi * (t - t0) / (t1 - t0)
    val = np.where(inside, np.sin(phase) ** 2, 0.0)
    der = np.where(inside, np.sin(2 * phase) * np.pi / (t1 - t0), 0.0)
    return val, der


def channels(n: int = 3, ee: bool = True) -> tuple[ChannelSpec, ...]:
    specs = [ChannelSpec(f"{k}_{i}", k, i) for k in ("q_cmd", "qd_cmd", "q_fb", "qd_fb")
             for i in range(1, n + 1)]
    if ee:
        specs += [ChannelSpec(f"ee_{a}", "ee_pos", axis=a) for a in "xy"]
        specs += [ChannelSpec(f"ee_v{a}", "ee_vel", axis=a) for a in "xy"]
    return tuple(specs)


def simulate(
    faults: list[dict] | None = None, seed: int = 0, ee: bool = True, arm: PlanarArm | None = None
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """One cycle (S, K) with faults, its truth components and truth (S, components).

    Fault dicts: {"kind": "joint", "joint": i, "t": [t0, t1], "size": rad} (a bump of the
    true joint angle), {"kind": "link", "link": i, "t0": s, "scale": f} (the true link length
    scaled from t0 on), {"kind": "bias", "joint": i, "t0": s, "size": rad} (an encoder bias),
    {"kind": "stuck", "joint": i, "t0": s} (the encoder freezes), {"kind": "nan", ...}.
    """
    arm = arm or PlanarArm()
    rng = np.random.default_rng(seed)
    t, q_cmd, qd_cmd = motion()
    lag = 0.02  # servo lag in s: the true motion trails the command slightly
    q = np.stack([np.interp(t - lag, t, q_cmd[:, i]) for i in range(3)], axis=1)
    qd = np.stack([np.interp(t - lag, t, qd_cmd[:, i]) for i in range(3)], axis=1)
    lengths = np.broadcast_to(arm.link_lengths, (len(t), 3)).copy()
    comps: list[str] = []
    truth: list[np.ndarray] = []
    q_meas_edit: list[dict] = []
    for f in faults or []:
        if f["kind"] == "joint":
            i = f["joint"] - 1
            val, der = bump(t, *f["t"])
            q[:, i] += f["size"] * val
            qd[:, i] += f["size"] * der
            comps.append(f"J{f['joint']}")
            truth.append(val > 0.05)
        elif f["kind"] == "link":
            on = t >= f["t0"]
            lengths[on, f["link"] - 1] *= f["scale"]
            comps.append(f"L{f['link']}")
            truth.append(on)
        else:
            q_meas_edit.append(f)
            comps.append(f"S:q_fb_{f['joint']}")
            truth.append(t >= f["t0"])
    theta = np.cumsum(q, axis=1)
    w = np.cumsum(qd, axis=1)
    ee_x = (lengths * np.cos(theta)).sum(axis=1)
    ee_y = (lengths * np.sin(theta)).sum(axis=1)
    ee_vx = -(lengths * w * np.sin(theta)).sum(axis=1)
    ee_vy = (lengths * w * np.cos(theta)).sum(axis=1)
    q_fb = q + rng.normal(0, 1e-4, q.shape)
    qd_fb = qd + rng.normal(0, 1e-3, qd.shape)
    for f in q_meas_edit:
        i, on = f["joint"] - 1, t >= f["t0"]
        if f["kind"] == "bias":
            q_fb[on, i] += f["size"]
        elif f["kind"] == "stuck":
            q_fb[on, i] = q_fb[np.argmax(on), i]
        elif f["kind"] == "nan":
            q_fb[on, i] = np.nan
    cols = [q_cmd, qd_cmd, q_fb, qd_fb]
    if ee:
        ee_cols = np.stack([ee_x, ee_y, ee_vx, ee_vy], axis=1)
        ee_cols += rng.normal(0, [2e-4, 2e-4, 2e-3, 2e-3], ee_cols.shape)
        cols.append(ee_cols)
    data = np.concatenate(cols, axis=1)
    truth_arr = np.stack(truth, axis=1) if truth else np.zeros((len(t), 0), bool)
    return data, comps, truth_arr


def recording(scenarios: list[list[dict]], ee: bool = True, seed: int = 0) -> Recording:
    """A Recording of one cycle per scenario, with the union of truth components."""
    cycles = [simulate(f, seed + k, ee) for k, f in enumerate(scenarios)]
    names = sorted({c for _, comps, _ in cycles for c in comps})
    truth = np.zeros((len(cycles), SAMPLES, len(names)), bool)
    for k, (_, comps, tr) in enumerate(cycles):
        for j, c in enumerate(comps):
            truth[k, :, names.index(c)] |= tr[:, j]
    labels = make_labels(len(cycles))
    labels["fault"] = np.array(
        ["+".join(sorted({f["kind"] for f in s})) or "none" for s in scenarios]
    )
    return Recording(
        data=np.stack([d for d, _, _ in cycles]),
        channels=channels(ee=ee),
        sample_time=DT,
        labels=labels,
        truth=truth,
        truth_components=tuple(names),
        meta={"source": "synthetic"},
    )


