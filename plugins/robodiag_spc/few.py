"""Limits for few, short references: leave-one-out run-level statistics (judge ``loo_rms``).

With few reference cycles the per-sample and batch limits cannot be estimated (a 99.9 % limit
from 3 cycles is a guess). Each cycle is instead summarised by the per-joint RMS of its
torque residual: the cycle's (time-aligned) joint torque minus the reference's mean torque.
For each reference cycle the same statistic against the mean of the *others* (leave-one-out)
shows how far a normal cycle falls from a reference it was not part of; the limit of joint j
is ``factor`` times the largest leave-one-out value, corrected for judging against all n
references rather than n - 1 (residual variance (1 + 1/n) against (1 + 1/(n - 1))). A
reference cycle among the recordings is judged leave-one-out: against the others, with limits
from the others. No false-alarm rate comes with so few references: the margin is stated
instead (statistic / limit).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Channel kinds tried for the residual, in order (a current stand-in arrives as tau_fb).
TORQUE_KINDS = ("tau_fb",)


def loo_rms(ref: np.ndarray) -> np.ndarray:
    """(n, joints): RMS over samples of each reference cycle minus the mean of the others."""
    n = ref.shape[0]
    others = (ref.sum(axis=0)[None] - ref) / (n - 1)
    return np.sqrt(((ref - others) ** 2).mean(axis=1))


def limits(ref: np.ndarray, factor: float) -> np.ndarray:
    """(joints,) limits of the per-joint RMS residual of a new cycle against all of `ref`."""
    n = ref.shape[0]
    correction = np.sqrt((1.0 + 1.0 / n) / (1.0 + 1.0 / (n - 1)))
    return factor * loo_rms(ref).max(axis=0) * correction


def judge(ref: np.ndarray, cycles: np.ndarray, same_as: np.ndarray, factor: float
          ) -> dict[str, np.ndarray]:
    """Statistic, limit and ratio (cycles, joints) of each cycle; a reference cycle judged LOO.

    ref: (n, samples, joints) aligned reference torques; cycles: (m, samples, joints);
    same_as: (m,) index of the reference cycle each cycle is (-1: a new cycle).
    """
    n = ref.shape[0]
    stat = np.sqrt(((cycles - ref.mean(axis=0)[None]) ** 2).mean(axis=1))
    limit = np.broadcast_to(limits(ref, factor), stat.shape).copy()
    for c in np.flatnonzero(same_as >= 0):  # few references: a loop over them is cheap
        i = int(same_as[c])
        rest = np.delete(ref, i, axis=0)
        stat[c] = np.sqrt(((cycles[c] - rest.mean(axis=0)) ** 2).mean(axis=0))
        limit[c] = limits(rest, factor) if n > 2 else np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(limit > 0, stat / limit, 0.0)
    return {"stat": stat, "limit": limit, "ratio": ratio}


def alarms(result: dict[str, np.ndarray], n_samples: int) -> list[dict[str, Any]]:
    """One alarm per cycle whose statistic exceeds its limit on any joint (known at its end)."""
    out = []
    ratio = result["ratio"]
    for c in np.flatnonzero((ratio > 1.0).any(axis=1)):
        j = int(np.argmax(ratio[c]))
        out.append({"cycle": int(c), "sample": n_samples - 1, "source": "loo_rms", "segment": 0,
                    "why": f"joint {j + 1} torque residual RMS {result['stat'][c, j]:.3g} > "
                           f"limit {result['limit'][c, j]:.3g} ({ratio[c, j]:.2f}x)"})
    return out
