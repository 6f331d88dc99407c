"""A generated continuous log of repeated moves (no cycle column), written as CSV, Parquet, bags.

A 6-joint arm moves from pose A to pose B and back (minimum-jerk moves, a dwell at each end),
over and over; joint torques follow a rigid-body-like law (inertia, gravity, viscous and
Coulomb friction) with sensor noise. ``worn`` raises joint 2's friction; ``speed`` scales the
moves' duration (a reference recorded at another speed). Dwell lengths vary by a few samples
from cycle to cycle, as a real controller's do.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

JOINTS = 6
SAMPLE_TIME = 0.01
MOVE_S = 0.8
DWELL_S = 0.25
POSE_A = np.array([0.0, -0.6, 0.9, 0.0, 0.5, 0.0])
POSE_B = np.array([1.2, -0.2, 0.4, 0.6, -0.3, 0.8])
INERTIA = np.array([2.0, 3.0, 1.5, 0.3, 0.2, 0.1])
GRAVITY = np.array([0.0, 25.0, 12.0, 0.0, 1.5, 0.0])
VISCOUS = np.array([4.0, 5.0, 3.0, 1.0, 0.8, 0.5])
COULOMB = np.array([2.0, 2.5, 1.5, 0.4, 0.3, 0.2])
TORQUE_CONSTANT = np.array([0.9, 1.1, 0.8, 0.3, 0.3, 0.2])  # N*m per A
WORN_JOINT = 2
WORN_FACTOR = 1.6
NOISE_TAU = 0.15
NOISE_Q = 2e-5


def _min_jerk(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def command(cycles: int, rng: np.random.Generator, speed: float = 1.0) -> np.ndarray:
    """(samples, joints) commanded angles of `cycles` round trips, starting at rest at A."""
    parts = [np.repeat(POSE_A[None], int(DWELL_S / SAMPLE_TIME), axis=0)]
    move = int(round(MOVE_S / speed / SAMPLE_TIME))
    shape = _min_jerk(move)[:, None]
    for _ in range(cycles):
        dwell_b = int(DWELL_S / SAMPLE_TIME) + int(rng.integers(-2, 3))
        dwell_a = int(DWELL_S / SAMPLE_TIME) + int(rng.integers(-2, 3))
        parts += [POSE_A + shape * (POSE_B - POSE_A), np.repeat(POSE_B[None], dwell_b, axis=0),
                  POSE_B + shape * (POSE_A - POSE_B), np.repeat(POSE_A[None], dwell_a, axis=0)]
    return np.concatenate(parts)


def torques(q: np.ndarray, rng: np.random.Generator, worn: bool) -> np.ndarray:
    """Joint torques of the motion q (samples, joints), with noise."""
    qd = np.gradient(q, SAMPLE_TIME, axis=0)
    qdd = np.gradient(qd, SAMPLE_TIME, axis=0)
    viscous, coulomb = VISCOUS.copy(), COULOMB.copy()
    if worn:
        viscous[WORN_JOINT - 1] *= WORN_FACTOR
        coulomb[WORN_JOINT - 1] *= WORN_FACTOR
    tau = INERTIA * qdd + GRAVITY * np.cos(q) + viscous * qd + coulomb * np.tanh(qd / 0.02)
    return tau + rng.normal(0.0, NOISE_TAU, tau.shape)


def segment(condition: str, cycles: int, seed: int, speed: float = 1.0,
            t0: float = 0.0) -> dict[str, np.ndarray]:
    """Columns of one condition's continuous stretch: time, q_cmd, q_fb, tau, current."""
    rng = np.random.default_rng(seed)
    q = command(cycles, rng, speed)
    q_fb = np.roll(q, 1, axis=0) + rng.normal(0.0, NOISE_Q, q.shape)
    q_fb[0] = q[0]
    tau = torques(q, rng, condition == "worn")
    t = t0 + np.arange(q.shape[0]) * SAMPLE_TIME
    cols = {"time": t, "condition": np.full(t.size, condition)}
    for j in range(JOINTS):
        cols[f"q_cmd_{j + 1}"] = q[:, j]
        cols[f"q_fb_{j + 1}"] = q_fb[:, j]
        cols[f"tau_{j + 1}"] = tau[:, j]
        cols[f"cur_{j + 1}"] = tau[:, j] / TORQUE_CONSTANT[j]
    return cols


#: The conditions of the standard log: reference, held-out normal, worn.
PLAN = (("normal", 12, 1), ("normal_later", 10, 2), ("worn", 8, 3))


def log(plan=PLAN, speed: dict[str, float] | None = None) -> dict[str, np.ndarray]:
    """All conditions one after another, time continuous."""
    out: dict[str, list[np.ndarray]] = {}
    t0 = 0.0
    for condition, cycles, seed in plan:
        part = segment(condition, cycles, seed, (speed or {}).get(condition, 1.0), t0)
        t0 = float(part["time"][-1]) + SAMPLE_TIME
        for k, v in part.items():
            out.setdefault(k, []).append(v)
    return {k: np.concatenate(v) for k, v in out.items()}


def write_csv(cols: dict[str, np.ndarray], path: Path, header: bool = True) -> Path:
    names = list(cols)
    text = np.column_stack([cols[n].astype(str) if cols[n].dtype.kind == "U"
                            else np.char.mod("%.17g", cols[n]) for n in names])
    lines = ([",".join(names)] if header else []) + [",".join(r) for r in text]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_parquet(cols: dict[str, np.ndarray], path: Path) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({k: pa.array(v) for k, v in cols.items()}), path)
    return path


def by_condition(cols: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
    """The log split into one stretch per condition (one file or bag each)."""
    out = {}
    for condition in dict.fromkeys(cols["condition"].tolist()):
        keep = cols["condition"] == condition
        out[condition] = {k: v[keep] for k, v in cols.items()}
    return out


def write_bags(cols: dict[str, np.ndarray], folder: Path, write_bag, storage: str = "mcap"
               ) -> tuple[list[str], list[str]]:
    """One ROS 2 JointState bag per condition: (bag paths, their classes)."""
    paths, labels = [], []
    for condition, part in by_condition(cols).items():
        stamps = np.round((part["time"] + 1_700_000_000.0) * 1e9).astype(np.int64)
        pos = np.column_stack([part[f"q_fb_{j + 1}"] for j in range(JOINTS)])
        vel = np.column_stack([part[f"q_cmd_{j + 1}"] for j in range(JOINTS)])  # command here
        eff = np.column_stack([part[f"tau_{j + 1}"] for j in range(JOINTS)])
        bag = write_bag(folder / f"{condition}_{storage}", stamps, pos, vel, eff, storage=storage)
        paths.append(str(bag))
        labels.append(condition)
    return paths, labels


TABLE_MAP = (
    [{"column": "q_cmd_{j}", "joints": list(range(1, JOINTS + 1)), "kind": "q_cmd"},
     {"column": "q_fb_{j}", "joints": list(range(1, JOINTS + 1)), "kind": "q_fb"},
     {"column": "tau_{j}", "joints": list(range(1, JOINTS + 1)), "kind": "tau_fb"}]
)
#: The bag carries the command in JointState.velocity (a test convention, see write_bags).
BAG_MAP = (
    [{"field": "velocity", "element": "joint_{j}", "joints": list(range(1, JOINTS + 1)),
      "kind": "q_cmd"},
     {"field": "position", "element": "joint_{j}", "joints": list(range(1, JOINTS + 1)),
      "kind": "q_fb"},
     {"field": "effort", "element": "joint_{j}", "joints": list(range(1, JOINTS + 1)),
      "kind": "tau_fb"}]
)
