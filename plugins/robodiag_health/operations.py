"""Evaluation-operation data: per-joint angle error and torque, and each joint's own samples.

An evaluation operation (one cycle of ``eval_original`` / ``eval_current``) sweeps each joint in
turn. ``meta["segments"]`` maps a joint (1-based, as str or int) to ``[first, end)`` sample indices
of its own motion; without it every joint is judged over the whole cycle.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from robodiag.errors import DataError
from robodiag.recording import Recording


def _where(rec: Recording, name: str) -> str:
    return f"{name} ({rec.meta.get('source', 'recording')})"


def _joint_number(key: object) -> int:
    """Joint of a ``meta["segments"]`` key: 5, "5" or "J5" -> 5 (ValueError otherwise)."""
    return int(str(key).lstrip("Jj"))


def evaluated_joints(rec: Recording, name: str) -> list[int]:
    """Joints to judge: those of ``meta["segments"]``, else every joint with a ``q_cmd_i``."""
    segments = rec.meta.get("segments")
    if segments:
        if not isinstance(segments, Mapping):
            raise DataError(
                f"{_where(rec, name)}: meta['segments'] must map joint -> [first, end), "
                f"got {type(segments).__name__}"
            )
        try:
            joints = sorted(_joint_number(j) for j in segments)
        except ValueError:
            raise DataError(
                f"{_where(rec, name)}: meta['segments'] keys must be joint numbers, "
                f"got {list(segments)}"
            ) from None
    else:
        joints = sorted(c.joint for c in rec.of_kind("q_cmd") if c.joint is not None)
    if not joints:
        raise DataError(f"{_where(rec, name)}: no joint channels q_cmd_i found to evaluate")
    return joints


def segment_mask(rec: Recording, joints: list[int], name: str) -> np.ndarray:
    """Bool (samples, joints): the samples of each joint's own motion."""
    segments = rec.meta.get("segments")
    mask = np.zeros((rec.n_samples, len(joints)), dtype=bool)
    if not segments:
        mask[:] = True
        return mask
    by_joint = {_joint_number(j): v for j, v in segments.items()}
    for col, joint in enumerate(joints):
        span = by_joint[joint]
        ok = isinstance(span, (list, tuple)) and len(span) == 2
        if not ok or not (0 <= int(span[0]) < int(span[1]) <= rec.n_samples):
            raise DataError(
                f"{_where(rec, name)}: segment of joint {joint} is {span!r}; need [first, end) "
                f"with 0 <= first < end <= {rec.n_samples}"
            )
        mask[int(span[0]) : int(span[1]), col] = True
    return mask


def joint_signals(rec: Recording, joints: list[int], name: str) -> tuple[np.ndarray, np.ndarray]:
    """Angle error q_cmd - q_fb and torque tau_fb, each (cycles, samples, joints)."""
    cmd = rec.data[:, :, [rec.index(f"q_cmd_{j}") for j in joints]]
    fb = rec.data[:, :, [rec.index(f"q_fb_{j}") for j in joints]]
    torque = rec.data[:, :, [rec.index(f"tau_fb_{j}") for j in joints]]
    angle_error = cmd - fb
    for label, values in (("angle error", angle_error), ("torque", torque)):
        bad = ~np.isfinite(values)
        if bad.any():
            cyc, smp, col = np.argwhere(bad)[0]
            raise DataError(
                f"{_where(rec, name)}: joint {joints[col]} {label} has {int(bad.sum())} NaN/inf "
                f"values (first at cycle {cyc}, sample {smp}); re-acquire or clean the operation"
            )
    return angle_error, torque
