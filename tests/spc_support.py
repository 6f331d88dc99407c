"""Helpers shared by the SPC tests (a support module, not a test module): stage configs and
runners on synthetic Recordings, and the per-point oracles of the vectorised code."""

from __future__ import annotations

import numpy as np
from omegaconf import OmegaConf

from robodiag import artifacts
from robodiag.context import StageContext
from robodiag.registry import get_stage

BASE_CFG = {
    "robot": {"name": "delta_drv90l"},
    "preprocess": {"name": "spc_channels", "joints": None, "velocity": "from_angles", "acc": True},
    "projection": {"name": "pca", "n_components": 1, "explained_variance": None},
    "chart": {"name": "xbar_r", "n": 5},
    "rules": {"name": "nelson", "thresholds": {"rule1": 50, "rule5": 100, "rule6": 300,
                                               "rule8": 200}},
    "spc": {"judge": "xbar_r", "segments": None, "plot_cycles": 6},
}


def config(**overrides):
    cfg = OmegaConf.create(BASE_CFG)
    for key, value in overrides.items():
        OmegaConf.update(cfg, key, value, merge=False)
    return cfg


def ctx(tmp_path, name="detect"):
    return StageContext(stage=name, plugin=f"spc.{name}", run_dir=tmp_path, quiet=True)


def run_baseline(ref, cfg, tmp_path):
    out = get_stage("spc.baseline").fn({"reference": ref}, cfg, ctx(tmp_path, "baseline"))
    # through the artifact store, as the runner passes it on
    path = artifacts.save(out["spc_baseline"], "spc_baseline", tmp_path, "spc_baseline")
    return artifacts.load(path, "spc_baseline")


def run_detect(recs, baseline, cfg, tmp_path):
    return get_stage("spc.detect").fn({"recordings": recs, "spc_baseline": baseline}, cfg,
                                      ctx(tmp_path))



def loop_nelson(values, center, sigma, k2=9, k3=6, k4=14, k5=2, m5=3, k6=4, m6=5, k7=15, k8=8):
    """Per-point loop over the Minitab definitions of Nelson rules 1-8 (reference only)."""
    n = len(values)
    v = [float(x) for x in values]
    c = [float(x) for x in np.broadcast_to(center, (n,))]
    s = [float(x) for x in np.broadcast_to(sigma, (n,))]
    dev = [v[i] - c[i] for i in range(n)]
    out = {r: np.zeros(n, dtype=bool) for r in range(1, 9)}

    def last(i, k):
        return range(i - k + 1, i + 1) if i >= k - 1 else None

    def m_of_n(i, zone, k, m):
        window = range(max(0, i - m + 1), i + 1)
        if dev[i] > zone * s[i]:
            return sum(dev[j] > zone * s[j] for j in window) >= k
        if dev[i] < -zone * s[i]:
            return sum(dev[j] < -zone * s[j] for j in window) >= k
        return False

    for i in range(n):
        out[1][i] = dev[i] > 3.0 * s[i] or dev[i] < -3.0 * s[i]
        w = last(i, k2)
        if w is not None:
            out[2][i] = all(dev[j] > 0 for j in w) or all(dev[j] < 0 for j in w)
        w = last(i, k3)
        if w is not None:
            steps = [dev[j] - dev[j - 1] for j in list(w)[1:]]
            out[3][i] = all(d > 0 for d in steps) or all(d < 0 for d in steps)
        w = last(i, k4)
        if w is not None:
            steps = [dev[j] - dev[j - 1] for j in list(w)[1:]]
            out[4][i] = all(steps[t] * steps[t - 1] < 0 for t in range(1, len(steps)))
        out[5][i] = m_of_n(i, 2.0, k5, m5)
        out[6][i] = m_of_n(i, 1.0, k6, m6)
        w = last(i, k7)
        if w is not None:
            out[7][i] = all(abs(dev[j]) < s[j] for j in w)
        w = last(i, k8)
        if w is not None:
            out[8][i] = all(dev[j] > s[j] or dev[j] < -s[j] for j in w)
    return out


def explicit_channels(pre, rec) -> np.ndarray:
    """The normalised channels written out one by one (the oracle of the fast transform)."""
    cols = []
    for j in pre.joints_:
        cols.append(rec.channel(f"q_cmd_{j}") - rec.channel(f"q_fb_{j}"))
    for j, q_err in zip(pre.joints_, list(cols), strict=True):
        cols.append(np.gradient(q_err, rec.sample_time, axis=1) if pre.velocity == "from_angles"
                    else rec.channel(f"qd_cmd_{j}") - rec.channel(f"qd_fb_{j}"))
    for a, j in enumerate(pre.joints_):
        cols.append(pre.tau_ref_[:, a] - rec.channel(f"tau_fb_{j}"))
    cols += [rec.channel(n) for n in pre.acc_channels_]
    raw = np.stack(cols, axis=-1)
    if pre.vibration_channels_:
        raw = np.concatenate([raw, pre.vibration_of(rec)], axis=-1)
    return (raw - pre.shift_) / pre.scale_
