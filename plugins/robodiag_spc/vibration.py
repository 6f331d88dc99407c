"""Vibration channel: rolling RMS of band-passed acceleration (beyond paper 001).

A loose belt moves a structural mode (on the twin's DRV90L joint 5: ~71 -> ~41 Hz) and shows in
the accelerometer spectrum rather than in the motor-side errors. ``band_rms`` turns each
accelerometer channel into the running RMS of its content in one frequency band, sample by
sample, so the SPC charts can watch it like any other channel.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag.errors import ConfigError

KEYS = ("band_hz", "window", "order")
DEFAULT_ORDER = 4


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)


def check_vibration(node: Any) -> dict[str, Any] | None:
    """Validated ``preprocess.vibration`` settings (band_hz, window, order) or None."""
    if node is None:
        return None
    where = "preprocess.vibration"
    if not isinstance(node, dict):
        raise ConfigError(
            f"{where}: {node!r} must be null or a mapping like {{band_hz: [20, 50], window: 25}}"
        )
    unknown = sorted(set(node) - set(KEYS))
    if unknown:
        raise ConfigError(f"unknown key '{where}.{unknown[0]}'; allowed: {', '.join(KEYS)}")
    band = node.get("band_hz")
    if (
        not isinstance(band, (list, tuple))
        or len(band) != 2
        or not all(_number(f) for f in band)
        or not 0 < band[0] < band[1]
    ):
        raise ConfigError(
            f"{where}.band_hz: {band!r} must be [low, high] in Hz with 0 < low < high, "
            "e.g. [20, 50]"
        )
    window = node.get("window")
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ConfigError(f"{where}.window: must be an integer >= 1 (samples), got {window!r}")
    order = node.get("order", DEFAULT_ORDER)
    if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 10:
        raise ConfigError(f"{where}.order: must be an integer in 1..10, got {order!r}")
    return {"band_hz": [float(band[0]), float(band[1])], "window": window, "order": order}


def check_nyquist(band_hz: list[float], sample_time: float) -> None:
    """ConfigError if the band does not lie inside (0, Nyquist) of `sample_time` sampling."""
    nyquist = 0.5 / sample_time
    if not band_hz[1] < nyquist:
        raise ConfigError(
            f"preprocess.vibration.band_hz: {band_hz} must lie inside (0, {nyquist:g}) Hz, the "
            f"Nyquist frequency of {sample_time * 1e3:g} ms sampling; lower the high edge"
        )


def centred_mean(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving mean along axis 1 over `window` samples (whole windows kept at the ends)."""
    n = x.shape[1]
    window = min(window, n)
    csum = np.zeros((x.shape[0], n + 1) + x.shape[2:])
    np.cumsum(x, axis=1, out=csum[:, 1:])
    hi = np.clip(np.arange(n) - window // 2 + window, window, n)
    return (csum[:, hi] - csum[:, hi - window]) / window


def band_rms(
    x: np.ndarray, sample_time: float, band_hz: list[float], window: int,
    order: int = DEFAULT_ORDER,
) -> np.ndarray:
    """Rolling RMS of `x` (cycles, samples, channels) band-passed to `band_hz`, same shape.

    Butterworth band-pass of `order` as second-order sections, applied forward and backward
    (zero phase, scipy ``sosfiltfilt``) along the sample axis of every cycle and channel at
    once; then the square root of the centred moving mean of its square over `window` samples.
    """
    from scipy.signal import butter, sosfiltfilt

    check_nyquist(band_hz, sample_time)
    sos = butter(order, band_hz, btype="bandpass", fs=1.0 / sample_time, output="sos")
    pad = min(3 * (2 * len(sos) + 1), x.shape[1] - 1)
    filtered = sosfiltfilt(sos, x, axis=1, padlen=max(pad, 0))
    return np.sqrt(centred_mean(filtered * filtered, window))
