"""The 19 SPC channels of paper 001 (§3.1.1) and their shift/scale normalisation."""

from __future__ import annotations

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.registry import component
from robodiag_spc.vibration import band_rms, check_nyquist, check_vibration

VELOCITY_SOURCES = ("from_angles", "channels")


@component("preprocess", "spc_channels")
class SpcChannels:
    """q_err, qd_err, tau_err per joint plus accelerometers, shifted and scaled on normal data.

    q_err = q_cmd − q_fb; qd_err = d(q_err)/dt from the angles (``velocity: from_angles``) or
    qd_cmd − qd_fb (``velocity: channels``); tau_err = tau_ref − tau_fb with tau_ref the
    per-sample mean of tau_fb over the normal reference cycles; accelerometer channels as they
    are. With ``vibration`` set, one more channel per accelerometer, ``vib_<name>``: the
    rolling RMS of its band-passed signal (see `robodiag_spc.vibration.band_rms`). Shift and
    scale are the mean and standard deviation of each channel over all normal samples.

    Args:
        joints: 1-based joints to use; None: every joint with a q_cmd channel; []: none
            (an accelerometer-only chart).
        velocity: ``from_angles`` or ``channels``.
        acc: include the accelerometer (kind ``acc``) channels.
        vibration: None (paper 001's channels) or ``{band_hz: [low, high], window: samples,
            order: 4}``: add the band RMS channel of every accelerometer (needs ``acc``).
    """

    def __init__(
        self, joints: list | None = None, velocity: str = "from_angles", acc: bool = True,
        vibration: dict | None = None,
    ) -> None:
        self.joints = joints
        self.velocity = velocity
        self.acc = acc
        self.vibration = vibration
        self._vibration = check_vibration(vibration)
        if self._vibration is not None and not acc:
            raise ConfigError(
                "preprocess.vibration is computed from the accelerometer channels; set "
                "preprocess.acc=true or vibration=null"
            )
        if velocity not in VELOCITY_SOURCES:
            raise ConfigError(
                f"preprocess.velocity: '{velocity}' is not one of {', '.join(VELOCITY_SOURCES)}"
            )
        if joints is not None and not all(
            isinstance(j, int) and not isinstance(j, bool) and j >= 1 for j in joints
        ):
            raise ConfigError(f"preprocess.joints: {joints!r} must be 1-based joint numbers")
        if joints == [] and not acc:
            raise ConfigError("preprocess: joints [] and acc false leave no channel; select some")

    # ------------------------------------------------------------------ channels
    def _joints(self, rec: Recording) -> list[int]:
        if self.joints is not None:
            return sorted(set(self.joints))
        found = sorted({c.joint for c in rec.of_kind("q_cmd") if c.joint is not None})
        if not found:
            raise DataError(
                f"{rec.meta.get('source', 'recording')}: no q_cmd_<i> channels; the SPC "
                "channels need q_cmd_i, q_fb_i and tau_fb_i per joint"
            )
        return found

    def _input_names(self, joints: list[int], acc_names: list[str]) -> list[str]:
        names = []
        for j in joints:
            names += [f"q_cmd_{j}", f"q_fb_{j}"]
            if self.velocity == "channels":
                names += [f"qd_cmd_{j}", f"qd_fb_{j}"]
            names.append(f"tau_fb_{j}")
        return names + acc_names

    def _check_inputs(self, rec: Recording, names: list[str]) -> None:
        missing = [n for n in names if not rec.has(n)]
        if missing:
            raise DataError(
                f"{rec.meta.get('source', 'recording')} lacks channel(s) {', '.join(missing)} "
                f"that preprocess 'spc_channels' needs; it has: {', '.join(rec.channel_names)}"
            )

    def errors(self, rec: Recording) -> np.ndarray:
        """Unscaled channels (cycles, samples, channels) in `channel_names_` order."""
        self._check_fitted()
        self._check_inputs(rec, self.input_channels_)
        if rec.n_samples != self.tau_ref_.shape[0]:
            raise DataError(
                f"{rec.meta.get('source', 'recording')} has {rec.n_samples} samples per cycle, "
                f"the normal reference {self.tau_ref_.shape[0]}; use cycles of the same task"
            )
        return self._errors(rec, self.joints_, self.tau_ref_)

    def _errors(self, rec: Recording, joints: list[int], tau_ref: np.ndarray | None) -> np.ndarray:
        col = {n: i for i, n in enumerate(rec.channel_names)}
        data = rec.data
        nj = len(joints)
        na = len(self.acc_channels_)
        nv = na if self._vibration is not None else 0
        out = np.empty((rec.n_cycles, rec.n_samples, 3 * nj + na + nv))
        q_cmd = data[:, :, [col[f"q_cmd_{j}"] for j in joints]]
        q_fb = data[:, :, [col[f"q_fb_{j}"] for j in joints]]
        np.subtract(q_cmd, q_fb, out=out[:, :, :nj])
        if self.velocity == "from_angles":
            if rec.n_samples < 2:
                raise DataError("preprocess: velocity from angles needs >= 2 samples per cycle")
            out[:, :, nj : 2 * nj] = np.gradient(out[:, :, :nj], rec.sample_time, axis=1)
        else:
            qd_cmd = data[:, :, [col[f"qd_cmd_{j}"] for j in joints]]
            qd_fb = data[:, :, [col[f"qd_fb_{j}"] for j in joints]]
            np.subtract(qd_cmd, qd_fb, out=out[:, :, nj : 2 * nj])
        tau_fb = data[:, :, [col[f"tau_fb_{j}"] for j in joints]]
        ref = tau_fb.mean(axis=0) if tau_ref is None else tau_ref
        np.subtract(ref[None], tau_fb, out=out[:, :, 2 * nj : 3 * nj])
        if self.acc_channels_:
            out[:, :, 3 * nj : 3 * nj + na] = data[:, :, [col[n] for n in self.acc_channels_]]
        if nv:
            out[:, :, 3 * nj + na :] = self.vibration_of(rec)
        return out

    def vibration_of(self, rec: Recording) -> np.ndarray:
        """Unscaled ``vib_<acc>`` channels (cycles, samples, accelerometers) of `rec`."""
        v = self._vibration
        if v is None:
            return np.empty((rec.n_cycles, rec.n_samples, 0))
        if rec.n_samples < 2:
            raise DataError("preprocess.vibration: needs >= 2 samples per cycle")
        acc = rec.data[:, :, [rec.index(n) for n in self.acc_channels_]]
        return band_rms(acc, rec.sample_time, v["band_hz"], v["window"], v["order"])

    @property
    def vibration_channels_(self) -> list[str]:
        """Names of the vibration channels (empty when ``vibration`` is off)."""
        return [f"vib_{n}" for n in self.acc_channels_] if self._vibration is not None else []

    # ------------------------------------------------------------------ fit/transform
    def fit(self, reference: Recording) -> SpcChannels:
        """Learn tau_ref (per-sample mean torque) and shift/scale from normal cycles."""
        joints = self._joints(reference)
        if self._vibration is not None:
            check_nyquist(self._vibration["band_hz"], reference.sample_time)
        self.acc_channels_ = [c.name for c in reference.of_kind("acc")] if self.acc else []
        names = self._input_names(joints, self.acc_channels_)
        self._check_inputs(reference, names)
        self.joints_ = joints
        self.input_channels_ = names
        self.channel_names_ = (
            [f"q_err_{j}" for j in joints]
            + [f"qd_err_{j}" for j in joints]
            + [f"tau_err_{j}" for j in joints]
            + list(self.acc_channels_)
            + self.vibration_channels_
        )
        self.channel_joints_ = joints * 3 + [0] * (len(self.channel_names_) - 3 * len(joints))
        self.tau_ref_ = reference.data[:, :, [reference.index(f"tau_fb_{j}") for j in joints]].mean(
            axis=0
        )
        raw = self._errors(reference, joints, self.tau_ref_)
        flat = raw.reshape(-1, raw.shape[-1])
        self.shift_ = flat.mean(axis=0)
        std = flat.std(axis=0)
        self.scale_ = np.where(std > 1e-12 * max(float(np.abs(flat).max()), 1e-300), std, 1.0)
        return self

    def transform(self, rec: Recording) -> np.ndarray:
        """Normalised channels, shape (cycles, samples, channels_)."""
        out = self.errors(rec)
        out -= self.shift_
        out /= self.scale_
        return out

    def _check_fitted(self) -> None:
        if not hasattr(self, "scale_"):
            raise DataError("preprocess 'spc_channels' is not fitted; run the spc baseline first")
