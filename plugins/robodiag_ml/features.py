"""Feature extraction for diagnosis (paper 001 §3.2.2): named features of labelled operations.

Works on any Recording (one operation per cycle). Channels are chosen by selector:

- a channel name (``tau_fb_5``, ``acc_z``, ``fx``);
- a derived error ``<x>_err_<i>`` = ``<x>_cmd_<i>`` - ``<x>_fb_<i>`` (``q_err_5``: the joint
  angle error of Eq. 1) when the Recording has no channel of that name;
- ``kind:<kind>``: every channel of a kind (``kind:force``, ``kind:tau_fb``);
- ``all``: every channel of the Recording.

Features: per-channel statistics of ``stats_channels`` (``mean``, ``var`` as Eqs. 10-11, and
``std``, ``min``, ``max``, ``rms``, ``ptp``) and FFT amplitudes of ``fft_channels`` at the lines
``fft_hz`` (nearest bin of the Hann-windowed, mean-removed spectrum), plus ``auto_lines``
lines per channel chosen in ``fit`` from the training spectra: the bins in ``auto_band_hz`` that
best separate the classes (ANOVA F statistic), at least ``min_separation_hz`` apart. Every
feature is named ``<channel>.<stat>`` or ``<channel>.fft_<f>hz``. Lines above the Nyquist
frequency are refused (from ``sample_time`` before anything runs, else from the data).
"""

from __future__ import annotations

import re
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.registry import component

STATS = {
    "mean": lambda x: x.mean(axis=1),
    "var": lambda x: x.var(axis=1),
    "std": lambda x: x.std(axis=1),
    "min": lambda x: x.min(axis=1),
    "max": lambda x: x.max(axis=1),
    "rms": lambda x: np.sqrt((x**2).mean(axis=1)),
    "ptp": lambda x: np.ptp(x, axis=1),
}
_ERR = re.compile(r"^(?P<base>.+)_err_(?P<joint>\d+)$")


class FeatureExtractor(Protocol):
    """The ``features`` kind: fit on labelled operations, then named features per operation.

    After ``fit``: ``feature_names_`` (one name per feature column, e.g. ``tau_fb_5.fft_38hz``).
    """

    def fit(self, rec: Recording, y: np.ndarray) -> FeatureExtractor: ...

    def transform(self, rec: Recording) -> np.ndarray: ...

    def fitted_state(self) -> dict[str, Any]: ...

    def with_state(self, state: dict[str, Any]) -> FeatureExtractor: ...


def resolve_channels(rec: Recording, selectors: list[str], where: str) -> list[str]:
    """Channel (or derived ``*_err_*``) names of `selectors` in `rec`, in selector order."""
    names: list[str] = []
    for sel in selectors:
        if sel == "all":
            names += [n for n in rec.channel_names if n not in names]
        elif sel.startswith("kind:"):
            found = [c.name for c in rec.of_kind(sel[5:])]
            if not found:
                raise DataError(f"{where}: no channel of kind '{sel[5:]}' in the operations; "
                                f"channels: {', '.join(rec.channel_names)}")
            names += [n for n in found if n not in names]
        elif rec.has(sel) or _derived(rec, sel) is not None:
            if sel not in names:
                names.append(sel)
        else:
            raise DataError(f"{where}: channel '{sel}' is not in the operations; channels: "
                            f"{', '.join(rec.channel_names)} (or <x>_err_<i>, kind:<kind>)")
    return names


def _derived(rec: Recording, name: str) -> tuple[str, str] | None:
    m = _ERR.match(name)
    if not m:
        return None
    cmd, fb = f"{m['base']}_cmd_{m['joint']}", f"{m['base']}_fb_{m['joint']}"
    return (cmd, fb) if rec.has(cmd) and rec.has(fb) else None


def signals(rec: Recording, names: list[str], segment: str | None = None) -> np.ndarray:
    """Values of channels or derived errors, shape (operations, samples, len(names))."""
    cols = []
    for name in names:
        if rec.has(name):
            cols.append(rec.channel(name))
        else:
            cmd, fb = _derived(rec, name)  # type: ignore[misc]
            cols.append(rec.channel(cmd) - rec.channel(fb))
    data = np.stack(cols, axis=-1) if cols else np.zeros((rec.n_cycles, rec.n_samples, 0))
    if segment is not None:
        segments = rec.meta.get("segments") or {}
        if str(segment) not in segments:
            raise DataError(f"features.segment '{segment}' is not a segment of the operations; "
                            f"segments: {', '.join(segments) or 'none'}")
        a, b = segments[str(segment)]
        data = data[:, int(a) : int(b)]
    return data


def spectrum(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies, amplitude) of the Hann-windowed, mean-removed x along axis 1."""
    n = x.shape[1]
    w = np.hanning(n)
    centred = x - x.mean(axis=1, keepdims=True)
    amp = np.abs(np.fft.rfft(centred * w[None, :, None], axis=1)) * (2.0 / w.sum())
    return np.fft.rfftfreq(n, dt), amp


def line_amplitudes(x: np.ndarray, dt: float, lines: ArrayLike) -> np.ndarray:
    """:func:`spectrum` at the bins nearest to `lines` only (a small DFT), shape (ops, lines)."""
    n = x.shape[0] if x.ndim == 1 else x.shape[1]
    bins = np.abs(np.fft.rfftfreq(n, dt)[None, :] - np.asarray(lines)[:, None]).argmin(axis=1)
    w = np.hanning(n)
    basis = w[:, None] * np.exp(-2j * np.pi * np.outer(np.arange(n), bins) / n)
    centred = x - x.mean(axis=1, keepdims=True)
    return np.abs(centred @ basis) * (2.0 / w.sum())


def _label(f: float) -> str:
    return f"{round(float(f), 2):g}"


@component("features", "signal_features")
class SignalFeatures:
    """Per-channel statistics and FFT lines (fixed and chosen from training spectra)."""

    def __init__(
        self,
        stats_channels: list | None = None,
        stats: list | None = None,
        fft_channels: list | None = None,
        fft_hz: list | None = None,
        auto_lines: int = 0,
        auto_band_hz: list | None = None,
        min_separation_hz: float = 2.0,
        segment: str | None = None,
        sample_time: float | None = None,
    ) -> None:
        self.stats_channels = stats_channels
        self.stats = stats
        self.fft_channels = fft_channels
        self.fft_hz = fft_hz
        self.auto_lines = auto_lines
        self.auto_band_hz = auto_band_hz
        self.min_separation_hz = min_separation_hz
        self.segment = segment
        self.sample_time = sample_time

    # ----------------------------------------------------------------- checks
    def validate_config(self) -> None:
        """ConfigError for bad settings, judged from config alone (before anything runs)."""
        for stat in self.stats or []:
            if stat not in STATS:
                raise ConfigError(f"features.stats: unknown statistic '{stat}'; choose from "
                                  f"{', '.join(STATS)}")
        for key in ("stats_channels", "fft_channels", "stats"):
            if not all(isinstance(v, str) for v in getattr(self, key) or []):
                raise ConfigError(f"features.{key} must be a list of names")
        for f in self.fft_hz or []:
            if isinstance(f, bool) or not isinstance(f, (int, float)) or f <= 0:
                raise ConfigError(f"features.fft_hz: {f!r} is not a frequency > 0 Hz")
        if self.auto_lines < 0:
            raise ConfigError(f"features.auto_lines must be >= 0, got {self.auto_lines}")
        if (self.fft_hz or self.auto_lines) and not self.fft_channels:
            raise ConfigError("features.fft_hz / auto_lines need features.fft_channels")
        band = self.auto_band_hz
        if band is not None and (len(band) != 2 or not 0 <= band[0] < band[1]):
            raise ConfigError(f"features.auto_band_hz must be [low, high] Hz, got {band!r}")
        if not (self.stats_channels and self.stats) and not self.fft_channels:
            raise ConfigError("features: no feature configured (set stats_channels + stats or "
                              "fft_channels + fft_hz/auto_lines)")
        if self.sample_time is not None:
            if self.sample_time <= 0:
                raise ConfigError(f"features.sample_time must be > 0 s, got {self.sample_time}")
            self._check_nyquist(float(self.sample_time), ConfigError, "features.sample_time")

    def _check_nyquist(self, dt: float, error: type, where: str) -> None:
        nyquist = 0.5 / dt
        high = [f for f in (self.fft_hz or []) if f > nyquist]
        if self.auto_band_hz is not None and self.auto_band_hz[1] > nyquist:
            high.append(self.auto_band_hz[1])
        if high:
            raise error(
                f"features.fft_hz / auto_band_hz {high[0]:g} Hz is above the Nyquist frequency "
                f"{nyquist:g} Hz of samples every {dt * 1000:g} ms ({where}); choose lines below "
                f"{nyquist:g} Hz"
            )

    def _check_data(self, rec: Recording) -> None:
        if self.sample_time is not None and abs(rec.sample_time - self.sample_time) > 1e-12:
            raise DataError(f"the operations are sampled every {rec.sample_time} s but "
                            f"features.sample_time is {self.sample_time} s; fix "
                            "features.sample_time")
        self._check_nyquist(rec.sample_time, DataError, "the operations")

    # ------------------------------------------------------------------- fit
    def _channels(self, rec: Recording) -> tuple[list[str], list[str]]:
        stats = resolve_channels(rec, list(self.stats_channels or []), "features.stats_channels")
        fft = resolve_channels(rec, list(self.fft_channels or []), "features.fft_channels")
        return stats, fft

    def fit(self, rec: Recording, y: np.ndarray) -> SignalFeatures:
        """Resolve channels; choose ``auto_lines`` FFT lines per channel from `rec` (training)."""
        self.validate_config()
        self._check_data(rec)
        stats_ch, fft_ch = self._channels(rec)
        lines = {ch: [float(f) for f in self.fft_hz or []] for ch in fft_ch}
        if self.auto_lines and fft_ch:
            freqs, amp = spectrum(signals(rec, fft_ch, self.segment), rec.sample_time)
            lo, hi = self.auto_band_hz or (0.0, 0.5 / rec.sample_time)
            for k, ch in enumerate(fft_ch):
                lines[ch] += _best_lines(freqs, amp[:, :, k], np.asarray(y), lo, hi,
                                         self.auto_lines, self.min_separation_hz, lines[ch])
        self.stats_channels_ = stats_ch
        self.lines_ = lines
        self.feature_names_ = self._names()
        return self

    def _names(self) -> list[str]:
        names = [f"{ch}.{s}" for ch in self.stats_channels_ for s in self.stats or []]
        names += [f"{ch}.fft_{_label(f)}hz" for ch, fs in self.lines_.items() for f in fs]
        return names

    def fitted_state(self) -> dict[str, Any]:
        """What ``fit`` learned (JSON-able, order kept): channels and ``[channel, [Hz...]]``."""
        return {"stats_channels": list(self.stats_channels_),
                "lines": [[ch, list(fs)] for ch, fs in self.lines_.items()]}

    def with_state(self, state: dict[str, Any]) -> SignalFeatures:
        """This extractor with a learned state (of ``fitted_state``) restored."""
        self.stats_channels_ = list(state["stats_channels"])
        self.lines_ = {str(ch): [float(f) for f in fs] for ch, fs in state["lines"]}
        self.feature_names_ = self._names()
        return self

    # -------------------------------------------------------------- transform
    def transform(self, rec: Recording) -> np.ndarray:
        """Features of every operation, shape (operations, len(feature_names_))."""
        if not hasattr(self, "lines_"):
            raise RuntimeError("SignalFeatures.transform before fit")
        self._check_data(rec)
        parts = []
        if self.stats_channels_ and self.stats:
            x = signals(rec, self.stats_channels_, self.segment)
            parts += [np.stack([STATS[s](x[:, :, k]) for s in self.stats], axis=1)
                      for k in range(x.shape[2])]
        if self.lines_:
            chans = [ch for ch, fs in self.lines_.items() if fs]
            x = signals(rec, chans, self.segment)
            for k, ch in enumerate(chans):
                parts.append(line_amplitudes(x[:, :, k], rec.sample_time, self.lines_[ch]))
        return np.concatenate(parts, axis=1) if parts else np.zeros((rec.n_cycles, 0))


def _best_lines(freqs: np.ndarray, amp: np.ndarray, y: np.ndarray, lo: float, hi: float,
                count: int, separation: float, taken: list[float]) -> list[float]:
    """The `count` bins in [lo, hi] with the largest ANOVA F across classes, `separation` apart."""
    classes = np.unique(y)
    if len(classes) < 2:
        return []
    n, k = len(y), len(classes)
    grand = amp.mean(axis=0)
    between = np.zeros(amp.shape[1])
    within = np.zeros(amp.shape[1])
    for c in classes:
        part = amp[y == c]
        between += len(part) * (part.mean(axis=0) - grand) ** 2
        within += ((part - part.mean(axis=0)) ** 2).sum(axis=0)
    f_stat = (between / (k - 1)) / np.maximum(within / max(n - k, 1), 1e-300)
    f_stat[(freqs < lo) | (freqs > hi) | (freqs <= 0)] = -np.inf
    chosen: list[float] = []
    for idx in np.argsort(-f_stat):
        if len(chosen) == count or not np.isfinite(f_stat[idx]):
            break
        f = float(freqs[idx])
        if all(abs(f - g) >= separation for g in chosen + list(taken)):
            chosen.append(round(f, 4))
    return chosen
