"""Analytical redundancy of the end-effector observation and the joint encoders.

When the observed tool point (a camera) is off the forward kinematics of the joint sensors, a
link of another length or a wrong encoder explains it. Per interval, a constant angle offset
of one encoder and a constant length change of one link are fitted to the samples that are off;
when an encoder offset explains the observation (and better than any link), that encoder is
implausible even though its own signal looks fine (a bias present from power-up, say).
"""

from __future__ import annotations

import numpy as np

from robodiag_fpde.variables import Kinematics, KinematicsPass, axis_index, kinematics_pass


def encoder_offsets(
    robot: Kinematics,
    q: np.ndarray,
    ee_pos: np.ndarray,
    axes: tuple[str, ...],
    index: np.ndarray,
    valid: np.ndarray,
    gate: float,
    explain: float = 0.9,
    frames: KinematicsPass | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Encoders the end-effector observation contradicts, per interval.

    Args:
        q: (C, S, n) joint sensors; ee_pos: (C, S, A) observed tool point along `axes`.
        index, valid: the interval layout (N, L).
        gate: distance (m) from the joint-sensor kinematics beyond which a sample is off.
        explain: share of the off-kinematics energy the encoder offset must explain.
        frames: the kinematics pass of `q` where the caller has it.

    Returns:
        suspect (C, N, n) bool and offset (C, N, n) rad: the angle to add to the encoder.
    """
    n = robot.n_joints
    c, nint = q.shape[0], index.shape[0]
    suspect = np.zeros((c, nint, n), dtype=bool)
    offset = np.zeros((c, nint, n))
    fk = frames if frames is not None else kinematics_pass(robot, q)
    r_all = ee_pos - fk.tool[..., axis_index(axes)]
    off_all = np.linalg.norm(r_all, axis=-1) >= gate  # (C, S)
    grid = off_all[:, index] & valid[None]  # (C, N, L)
    cyc, itv = np.nonzero(grid.any(axis=-1))
    if cyc.size == 0:
        return suspect, offset
    rows = (cyc[:, None], index[itv])
    mask = grid[cyc, itv][..., None]  # (M, L, 1)
    r = np.where(mask, r_all[rows], 0.0)  # (M, L, A)
    part, cols = fk.take(rows), axis_index(axes)  # the Jacobian and link bases of those rows
    jac_rows, dpos = part.jacobian()[..., cols, :], part.bases()[0][..., cols]
    jac = np.where(mask[..., None], jac_rows, 0.0)  # (M, L, A, n)
    dpos = np.where(mask[..., None], dpos, 0.0)  # (M, L, n, A)
    energy = np.einsum("mla,mla->m", r, r)

    def fit(cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # cols (M, L, n, A)
        num = np.einsum("mlka,mla->mk", cols, r)
        den = np.maximum(np.einsum("mlka,mlka->mk", cols, cols), 1e-12)
        return num / den, energy[:, None] - num**2 / den

    delta, e_joint = fit(np.swapaxes(jac, -1, -2))
    _, e_link = fit(dpos)
    best = e_joint.argmin(axis=-1)
    pick = np.arange(len(cyc))
    e_best = e_joint[pick, best]
    hit = (e_best <= (1.0 - explain) * energy) & (e_best < e_link.min(axis=-1))
    suspect[cyc[hit], itv[hit], best[hit]] = True
    offset[cyc[hit], itv[hit], best[hit]] = delta[pick, best][hit]
    return suspect, offset
