"""Preprocessing and PCA projection folded into one affine map of the raw channels (fast path).

Every SPC channel is affine in the raw channels (q_err = q_cmd − q_fb, tau_err = tau_ref(T) −
tau_fb, shift/scale) except qd_err from angles, which is the time derivative of an affine map;
np.gradient is linear, so it commutes with the channel mix. The PCA scores are therefore
y = X·A + d/dt(X·B) + c(T) for the raw data X: one matrix product over the samples instead of
materialising the 19 normalised channels. The vibration channels (band RMS, not affine) are
computed on their own and added through their PCA weights: y += V·Aᵥ.
"""

from __future__ import annotations

import numpy as np

from robodiag.recording import Recording
from robodiag_spc.preprocess import SpcChannels
from robodiag_spc.projection import PcaProjection


class FusedProjection:
    """PCA scores of a Recording straight from its raw channels; equal to transform∘transform."""

    def __init__(self, pre: SpcChannels, proj: PcaProjection) -> None:
        self.pre = pre
        self.proj = proj
        scaled = proj.components_ / pre.scale_  # (k, channels)
        self._scaled = scaled
        self._const = (pre.shift_ / pre.scale_ + proj.mean_) @ proj.components_.T
        nj = len(pre.joints_)
        self.offset_ = pre.tau_ref_ @ scaled[:, 2 * nj : 3 * nj].T - self._const  # (samples, k)

    def weights(self, names: tuple[str, ...] | list[str]) -> tuple[np.ndarray, bool]:
        """(W, uses_gradient): W (len(names), 2k) maps raw columns to [direct | differentiated]."""
        pre, s = self.pre, self._scaled
        k, nj = s.shape[0], len(pre.joints_)
        col = {n: i for i, n in enumerate(names)}
        w = np.zeros((len(names), 2 * k))
        grad = pre.velocity == "from_angles"
        for a, j in enumerate(pre.joints_):
            w[col[f"q_cmd_{j}"], :k] += s[:, a]
            w[col[f"q_fb_{j}"], :k] -= s[:, a]
            if grad:
                w[col[f"q_cmd_{j}"], k:] += s[:, nj + a]
                w[col[f"q_fb_{j}"], k:] -= s[:, nj + a]
            else:
                w[col[f"qd_cmd_{j}"], :k] += s[:, nj + a]
                w[col[f"qd_fb_{j}"], :k] -= s[:, nj + a]
            w[col[f"tau_fb_{j}"], :k] -= s[:, 2 * nj + a]
        for b, name in enumerate(pre.acc_channels_):
            w[col[name], :k] += s[:, 3 * nj + b]
        return w, grad

    def transform(self, rec: Recording) -> np.ndarray:
        """Scores (cycles, samples, k) of `rec` (its used channels must be finite)."""
        w, grad = self.weights(rec.channel_names)
        y = self._apply(rec.data, w, grad, rec.sample_time)
        if not np.isfinite(y).all():  # NaN/inf in a channel the model does not use: skip it
            used = np.flatnonzero(np.abs(w).sum(axis=1) > 0)
            y = self._apply(rec.data[:, :, used], w[used], grad, rec.sample_time)
        pre = self.pre
        if pre.vibration_channels_:
            first = 3 * len(pre.joints_) + len(pre.acc_channels_)
            y += pre.vibration_of(rec) @ self._scaled[:, first:].T
        return y

    def _apply(self, data: np.ndarray, w: np.ndarray, grad: bool, dt: float) -> np.ndarray:
        k = w.shape[1] // 2
        if not grad:
            w = w[:, :k]
        out = (data.reshape(-1, data.shape[-1]) @ w).reshape(data.shape[0], data.shape[1], -1)
        y = out[:, :, :k] + self.offset_
        if grad:
            y += np.gradient(out[:, :, k:], dt, axis=1)
        return y
