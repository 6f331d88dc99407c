"""Novelty score of diagnostic operations: Mahalanobis distance to the known severity curves.

For each joint and each known fault kind, the training operations' mean features at each
severity factor, from the joint's healthy mean up through the severities in order, form a
polyline (a "severity curve"; the last segment goes on as a ray: larger faults of a known kind
stay known). The score of an operation is its smallest Mahalanobis distance to any
curve of its own joint (each kind its own metric, see `fit_curves`), divided by the spread of
the nearest point's group (interpolated along a segment: larger faults vary more from unit to
unit). The threshold is set from the scores of units held out of the fit
(`robodiag_ml.unit_model`). Everything is plain numbers (JSON), stored with the model.
"""

from __future__ import annotations

from typing import Any

import numpy as np

SHRINK = 1e-3  # ridge on the pooled covariance, share of its mean variance
KIND_SHRINK = 0.05  # ridge on each kind's residual covariance


def _whitening(cov: np.ndarray, shrink: float) -> np.ndarray:
    """L^-1 of the Cholesky factor of `cov` shrunk towards its mean variance."""
    d = cov.shape[0]
    cov = (1 - shrink) * cov + shrink * max(float(np.trace(cov)) / d, 1e-12) * np.eye(d)
    return np.linalg.inv(np.linalg.cholesky(cov))


def fit_curves(X: np.ndarray, kind: np.ndarray, joint: np.ndarray, factor: np.ndarray
               ) -> dict[str, Any]:
    """Severity curves of features `X` (healthy rows: kind ``normal``, factor 0).

    Each (kind, joint) has its own metric: the features are whitened by the pooled
    within-group covariance, then by the covariance of that kind's residuals, each divided
    by its group's spread (so the shape is shared across severities, the size is not).
    """
    d = X.shape[1]
    groups = sorted(set(zip(kind.tolist(), joint.tolist(), factor.tolist(), strict=True)))
    residual = np.empty_like(X)
    means: dict[tuple, np.ndarray] = {}
    member = {}
    for g in groups:
        rows = (kind == g[0]) & (joint == g[1]) & (factor == g[2])
        member[g] = rows
        means[g] = X[rows].mean(axis=0)
        residual[rows] = X[rows] - means[g]
    pooled = _whitening(np.atleast_2d(np.cov(residual, rowvar=False)), SHRINK)
    rz = residual @ pooled.T

    def spread(rows: np.ndarray, metric: np.ndarray) -> float:
        z = rz[rows] @ metric.T
        return max(float(np.sqrt((z**2).sum(axis=1).mean() / d)), 1e-6)

    curves: dict[str, dict[str, list]] = {}
    for j in sorted(set(joint.tolist())):
        if ("normal", j, 0.0) not in means:
            continue
        for k in sorted({g[0] for g in groups if g[1] == j}):
            order = sorted((g for g in groups if g[0] == k and g[1] == j), key=lambda g: g[2])
            keys = order if k == "normal" else [("normal", j, 0.0), *order]
            rows = np.zeros(len(X), dtype=bool)
            scaled = np.zeros_like(rz)
            for g in order:
                rows |= member[g]
                scaled[member[g]] = rz[member[g]] / spread(member[g], np.eye(d))
            own = (_whitening(np.atleast_2d(np.cov(scaled[rows], rowvar=False)), KIND_SHRINK)
                   if rows.sum() > d else np.eye(d))
            curves[f"{j}:{k}"] = {
                "whiten": (own @ pooled).tolist(),
                "points": [means[g].tolist() for g in keys],
                "spread": [spread(member[g], own) for g in keys]}
    return {"curves": curves}


def _segment_distance(z: np.ndarray, a: np.ndarray, b: np.ndarray, sa: float, sb: float,
                      ray: bool) -> np.ndarray:
    """Distance of rows `z` to segment a-b (a ray from a through b when `ray`), in units of
    the spread interpolated between `sa` at a and `sb` at b (held beyond b)."""
    d = b - a
    length = float(d @ d)
    if length <= 0:
        return np.linalg.norm(z - a, axis=1) / sa
    t = ((z - a) @ d) / length
    t = np.maximum(t, 0.0) if ray else np.clip(t, 0.0, 1.0)
    scale = sa + np.minimum(t, 1.0) * (sb - sa)
    return np.linalg.norm(z - (a + t[:, None] * d), axis=1) / scale


def scores(model: dict[str, Any], X: np.ndarray, joint: np.ndarray) -> np.ndarray:
    """Novelty score of each row of `X` (its distance to its joint's nearest known curve)."""
    out = np.full(len(X), np.inf)
    for key, curve in model["curves"].items():
        j = int(key.split(":", 1)[0])
        rows = joint == j
        if not rows.any():
            continue
        whiten = np.asarray(curve["whiten"])
        p = np.asarray(curve["points"]) @ whiten.T
        sp = curve["spread"]
        zj = X[rows] @ whiten.T
        best = np.linalg.norm(zj - p[0], axis=1) / sp[0]
        for s in range(len(p) - 1):
            best = np.minimum(best, _segment_distance(zj, p[s], p[s + 1], sp[s], sp[s + 1],
                                                      s == len(p) - 2))
        out[rows] = np.minimum(out[rows], best)
    return out
