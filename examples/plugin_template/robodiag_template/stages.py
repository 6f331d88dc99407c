"""The template plugin's stage: tracking-error drift of each joint against the reference."""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.registry import create_from_config, stage


def _joints(rec: Recording, wanted: list[int] | None) -> list[int]:
    have = sorted(c.joint for c in rec.channels if c.kind == "q_cmd" and c.joint is not None)
    joints = have if wanted is None else list(wanted)
    missing = [j for j in joints if j not in have]
    if missing or not joints:
        raise DataError(f"drift: joints {missing or joints} have no q_cmd/q_fb channels; "
                        f"the recording has joints {have}")
    return joints


def _error(rec: Recording, joints: list[int]) -> np.ndarray:
    """|q_cmd - q_fb| averaged over samples: (cycles, joints)."""
    names = [c.name for c in rec.channels]
    cols = [(names.index(f"q_cmd_{j}"), names.index(f"q_fb_{j}")) for j in joints]
    cmd = rec.data[:, :, [a for a, _ in cols]]
    fb = rec.data[:, :, [b for _, b in cols]]
    return np.abs(cmd - fb).mean(axis=1)


def _check(cfg: Any) -> None:
    if not cfg.drift.threshold > 0:
        raise ConfigError(f"drift.threshold must be > 0, got {cfg.drift.threshold}")


@stage(
    "template.drift",
    needs={"reference": "recording", "recordings": "recording"},
    makes={"drift": "drift_report"},
    config=("drift", "smoother"),
    judges=True,
    check=_check,
)
def drift(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Per-joint drift of the mean tracking error, smoothed over cycles, in reference sigmas."""
    ref, rec = inputs["reference"], inputs["recordings"]
    joints = _joints(ref, None if cfg.drift.joints is None else list(cfg.drift.joints))
    base = _error(ref, joints)
    if base.shape[0] < 2:
        raise DataError("drift: the reference needs at least 2 cycles for its spread")
    smoother = create_from_config("smoother", cfg.smoother, "smoother")
    current = smoother.smooth(_error(rec, joints).T).T  # smoothed over cycles, per joint
    sigma = np.maximum(base.std(axis=0, ddof=1), 1e-12)
    z = (current - base.mean(axis=0)) / sigma
    worst = np.unravel_index(int(np.argmax(np.abs(z))), z.shape)
    detected = bool(np.abs(z).max() > float(cfg.drift.threshold))
    drifted = [joints[i] for i in np.flatnonzero(np.abs(z).max(axis=0) > cfg.drift.threshold)]
    return {
        "drift": {"z": z, "joints": joints, "threshold": float(cfg.drift.threshold)},
        "metrics": {"max_drift_sigma": float(np.abs(z).max())},
        "summary": {"fault_detected": detected, "max_drift_sigma": float(np.abs(z).max()),
                    "drifted_joints": drifted, "worst_joint": joints[worst[1]]},
        "text": f"tracking-error drift: max {np.abs(z).max():.1f} sigma on joint "
                f"{joints[worst[1]]}; drifted joints: {drifted or 'none'}",
    }
