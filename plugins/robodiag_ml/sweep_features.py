"""Features of diagnostic sweep operations, absolute or relative to the unit's own baseline.

Each operation sweeps one joint (its ``labels["joint"]``); the features describe that joint,
named the same whatever the joint, so one model serves every joint:

- torque ``tau_fb_<j>``: ``tau.mean`` (gravity, load), ``tau.odd`` (mean of the torque times
  the direction of motion while moving: friction), ``tau.std``, ``tau.hf`` (RMS above
  ``hf_hz``);
- angle error ``q_err_<j>`` = ``q_cmd_<j>`` - ``q_fb_<j>``: ``qerr.mean``, ``qerr.odd``
  (lag), ``qerr.std``, ``qerr.hf``; speed error: ``qderr.std``;
- accelerometer ``acc_z``: ``acc.std`` and the RMS in each band of ``bands_hz``;
- ``joint_<j>``: 1 for the swept joint (one-hot over the joints seen in training).

``reference: relative`` (default) takes each feature relative to the mean of the same unit's
commissioning operations of that joint (``labels["role"] == "reference"``, matched by
``labels["unit"]``): levels as the change in units of the baseline's spread, ``odd`` terms as
the relative change, spreads and band RMS as log ratios. The model then learns the change of a
unit, not the unit. ``reference: absolute`` gives the raw values (for comparison).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.registry import component

REFERENCES = ("relative", "absolute")
LEVELS = {"tau.mean": "tau.std", "qerr.mean": "qerr.std"}  # level -> its baseline spread
ODD = {"tau.odd": "tau.std", "qerr.odd": "qerr.std"}
_MOVING = 0.2  # share of the peak commanded speed above which a sample counts as moving


@component("features", "sweep_features")
class SweepFeatures:
    """Joint-generic features of one-joint sweep operations, relative to the unit's baseline."""

    def __init__(self, reference: str = "relative", hf_hz: float = 20.0,
                 bands_hz: list | None = None, sample_time: float | None = None) -> None:
        self.reference = reference
        self.hf_hz = hf_hz
        self.bands_hz = [[20.0, 45.0], [45.0, 80.0]] if bands_hz is None else bands_hz
        self.sample_time = sample_time
        self.joints_: list[int] = []

    # ----------------------------------------------------------------- checks
    def validate_config(self) -> None:
        """ConfigError for bad settings, judged from config alone (before anything runs)."""
        if self.reference not in REFERENCES:
            raise ConfigError(f"features.reference must be relative or absolute, got "
                              f"{self.reference!r}")
        bands = self.bands_hz
        if not isinstance(bands, list) or not all(
                isinstance(b, list) and len(b) == 2 and 0 <= b[0] < b[1] for b in bands):
            raise ConfigError(f"features.bands_hz must be a list of [low, high] Hz, got {bands!r}")
        if not self.hf_hz > 0:
            raise ConfigError(f"features.hf_hz must be > 0 Hz, got {self.hf_hz!r}")
        if self.sample_time is not None:
            nyquist = 0.5 / float(self.sample_time)
            high = [b[1] for b in bands if b[1] > nyquist] + (
                [self.hf_hz] if self.hf_hz >= nyquist else [])
            if high:
                raise ConfigError(f"features.bands_hz / hf_hz {high[0]:g} Hz is above the "
                                  f"Nyquist frequency {nyquist:g} Hz of the operations")

    # ------------------------------------------------------------------ names
    def _raw_names(self) -> list[str]:
        return (["tau.mean", "tau.odd", "tau.std", "tau.hf", "qerr.mean", "qerr.odd",
                 "qerr.std", "qerr.hf", "qderr.std", "acc.std"]
                + [f"acc.band_{lo:g}_{hi:g}hz" for lo, hi in self.bands_hz])

    @property
    def signal_names_(self) -> list[str]:
        """The features that describe the signals (without the joint indicator)."""
        return self._raw_names()

    @property
    def feature_names_(self) -> list[str]:
        return self._raw_names() + [f"joint_{j}" for j in self.joints_]

    def fitted_state(self) -> dict[str, Any]:
        return {"joints": list(self.joints_)}

    def with_state(self, state: dict[str, Any]) -> SweepFeatures:
        self.joints_ = [int(j) for j in state.get("joints", [])]
        return self

    # -------------------------------------------------------------- features
    def fit(self, rec: Recording, y: Any = None) -> SweepFeatures:
        self.joints_ = sorted({int(j) for j in _labels(rec, "joint")})
        return self

    def raw(self, rec: Recording) -> np.ndarray:
        """Absolute signal features (cycles, len(signal_names_)) of every operation."""
        if self.sample_time is not None and abs(rec.sample_time - self.sample_time) > 1e-12:
            raise DataError(f"the operations are sampled every {rec.sample_time} s but "
                            f"features.sample_time is {self.sample_time} s")
        joints = _labels(rec, "joint").astype(int)

        def take(prefix: str) -> np.ndarray:
            idx = np.array([rec.index(f"{prefix}_{j}") for j in joints])
            return np.take_along_axis(rec.data, idx[:, None, None], axis=2)[:, :, 0]

        tau, qd_cmd = take("tau_fb"), take("qd_cmd")
        qerr, qderr = take("q_cmd") - take("q_fb"), qd_cmd - take("qd_fb")
        acc = rec.channel("acc_z")
        peak = np.abs(qd_cmd).max(axis=1, keepdims=True)
        moving = np.abs(qd_cmd) > _MOVING * np.maximum(peak, 1e-12)
        sign = np.sign(qd_cmd) * moving
        n_moving = np.maximum(moving.sum(axis=1), 1)
        freqs = np.fft.rfftfreq(rec.n_samples, rec.sample_time)

        def band_rms(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
            spec = np.abs(np.fft.rfft(x - x.mean(axis=1, keepdims=True), axis=1)) ** 2
            sel = (freqs >= lo) & (freqs < hi)
            return np.sqrt(2.0 * spec[:, sel].sum(axis=1)) / rec.n_samples

        nyquist = 0.5 / rec.sample_time
        cols = [tau.mean(axis=1), (tau * sign).sum(axis=1) / n_moving, tau.std(axis=1),
                band_rms(tau, self.hf_hz, nyquist + 1), qerr.mean(axis=1),
                (qerr * sign).sum(axis=1) / n_moving, qerr.std(axis=1),
                band_rms(qerr, self.hf_hz, nyquist + 1), qderr.std(axis=1), acc.std(axis=1)]
        cols += [band_rms(acc, lo, hi) for lo, hi in self.bands_hz]
        return np.stack(cols, axis=1)

    def relative(self, raw: np.ndarray, rec: Recording) -> np.ndarray:
        """`raw` relative to the mean of each unit's commissioning operations of the joint."""
        names = self._raw_names()
        units, joints = _labels(rec, "unit"), _labels(rec, "joint").astype(int)
        reference = _labels(rec, "role") == "reference"
        out = np.empty_like(raw)
        for key in sorted(set(zip(units.tolist(), joints.tolist(), strict=True))):
            rows = (units == key[0]) & (joints == key[1])
            ref = rows & reference
            if not ref.any():
                raise DataError(f"unit {key[0]} has no commissioning (reference) operations of "
                                f"joint {key[1]}; relative features need them "
                                "(or features.reference=absolute)")
            base = raw[ref].mean(axis=0)
            for k, name in enumerate(names):
                x = raw[rows, k]
                if name in LEVELS:
                    spread = base[names.index(LEVELS[name])]
                    out[rows, k] = (x - base[k]) / max(spread, 1e-12)
                elif name in ODD:
                    scale = max(abs(base[k]), 0.1 * base[names.index(ODD[name])], 1e-12)
                    out[rows, k] = (x - base[k]) / scale
                else:
                    out[rows, k] = np.log(np.maximum(x, 1e-15) / max(base[k], 1e-15))
        return out

    def signals(self, rec: Recording) -> np.ndarray:
        """The signal features (absolute or relative, per ``reference``) of every operation."""
        raw = self.raw(rec)
        return self.relative(raw, rec) if self.reference == "relative" else raw

    def transform(self, rec: Recording) -> np.ndarray:
        """Signal features and the joint indicator of every operation (cycles, features)."""
        joints = _labels(rec, "joint").astype(int)
        unknown = sorted(set(joints.tolist()) - set(self.joints_))
        if unknown:
            raise DataError(f"joint {unknown[0]} was not among the joints the model was "
                            f"trained on ({', '.join(map(str, self.joints_))}); train it on "
                            "a fleet that sweeps that joint (fleet.joints)")
        onehot = (joints[:, None] == np.asarray(self.joints_)[None, :]).astype(float)
        return np.concatenate([self.signals(rec), onehot], axis=1)


def _labels(rec: Recording, key: str) -> np.ndarray:
    if key not in rec.labels:
        raise DataError(f"the operations have no per-cycle label '{key}'; sweep features need "
                        "the diagnostic operations of sim.acquire_fleet / "
                        "sim.acquire_diagnostic_current (labels unit, joint, role)")
    return np.asarray(rec.labels[key])
