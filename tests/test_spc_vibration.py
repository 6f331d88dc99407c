"""The optional vibration channel of spc_channels: band RMS of the accelerometer."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import robodiag_spc.plugin  # noqa: F401
from omegaconf import OmegaConf
from robodiag_spc.model import fit_model, from_bundle, to_bundle
from robodiag_spc.preprocess import SpcChannels
from robodiag_spc.projection import PcaProjection
from robodiag_spc.settings import parse_settings
from robodiag_spc.vibration import band_rms, centred_mean
from spc_support import explicit_channels

from robodiag.errors import ConfigError
from robodiag.registry import create_from_config
from robodiag.testing import SAMPLE_TIME as DT
from robodiag.testing import compose
from robodiag.testing import synthetic_recording as make_recording

VIB = {"band_hz": [9.0, 13.0], "window": 25}


@pytest.fixture(scope="module")
def reference():
    return make_recording(10, seed=11, n_samples=600)


def test_band_rms_of_sinusoids_in_and_out_of_band() -> None:
    t = np.arange(2000) * DT  # 83.3 Hz Nyquist
    amp = 2.0
    x = np.stack([amp * np.sin(2 * np.pi * f * t) for f in (35.0, 5.0, 75.0)], axis=-1)[None]
    rms = band_rms(x, DT, [20.0, 50.0], window=50)
    inner = rms[0, 200:-200]
    np.testing.assert_allclose(inner[:, 0], amp / np.sqrt(2), rtol=0.02)  # in band: A/sqrt(2)
    assert inner[:, 1].max() < 0.01 * amp and inner[:, 2].max() < 0.05 * amp  # out of band
    assert rms.shape == x.shape and np.isfinite(rms).all()


def test_band_rms_is_per_cycle_and_channel() -> None:
    rng = np.random.default_rng(3)
    x = rng.standard_normal((3, 400, 2))
    together = band_rms(x, DT, [20.0, 50.0], window=7)
    for c in range(3):
        for k in range(2):
            np.testing.assert_allclose(together[c, :, k],
                                       band_rms(x[c : c + 1, :, k : k + 1], DT, [20.0, 50.0],
                                                window=7)[0, :, 0], rtol=1e-12)


def test_centred_mean_equals_explicit_windows() -> None:
    x = np.random.default_rng(4).standard_normal((2, 11, 3))
    for w in (1, 2, 5, 11, 30):
        got = centred_mean(x, w)
        ww = min(w, 11)
        for i in range(11):
            lo = min(max(i - ww // 2, 0), 11 - ww)
            np.testing.assert_allclose(got[:, i], x[:, lo : lo + ww].mean(axis=1), atol=1e-12)


def test_vibration_is_off_by_default(reference) -> None:
    node = OmegaConf.to_container(compose([]).preprocess)
    assert node["name"] == "spc_channels" and node["vibration"] is None
    pre = create_from_config("preprocess", node, "preprocess").fit(reference)
    assert len(pre.channel_names_) == 19 and pre.channel_names_[-1] == "acc_z"
    assert pre.vibration_channels_ == []
    np.testing.assert_array_equal(pre.errors(reference), SpcChannels().fit(reference).errors(
        reference))


def test_vibration_channel_is_the_band_rms_of_the_accelerometer(reference) -> None:
    pre = SpcChannels(vibration=VIB).fit(reference)
    assert pre.channel_names_[-2:] == ["acc_z", "vib_acc_z"]
    assert pre.channel_joints_[-2:] == [0, 0] and len(pre.channel_joints_) == 20
    raw = pre.errors(reference)
    np.testing.assert_allclose(raw[:, :, :19], SpcChannels().fit(reference).errors(reference))
    expected = band_rms(reference.channel("acc_z")[:, :, None], DT, [9.0, 13.0], 25)[:, :, 0]
    np.testing.assert_allclose(raw[:, :, 19], expected)
    # the synthetic belt fault adds an 11 Hz tone to acc_z: its band RMS rises far beyond normal
    belt = make_recording(3, "belt", seed=12, n_samples=600)
    z = pre.transform(belt)[:, 100:-100, 19]
    assert z.mean() > 10.0


def test_transform_adds_the_vibration_channel(reference) -> None:
    pre = SpcChannels(vibration=VIB).fit(reference)
    rec = make_recording(3, "belt", seed=12, n_samples=600)
    np.testing.assert_allclose(pre.transform(rec), explicit_channels(pre, rec), rtol=1e-9,
                               atol=1e-9)


def test_accelerometer_only_chart(reference) -> None:
    pre = SpcChannels(joints=[], vibration=VIB).fit(reference)
    assert pre.channel_names_ == ["acc_z", "vib_acc_z"] and pre.channel_joints_ == [0, 0]
    rec = make_recording(2, "belt", seed=14, n_samples=600)
    np.testing.assert_allclose(pre.transform(rec), explicit_channels(pre, rec), rtol=1e-9,
                               atol=1e-9)
    with pytest.raises(ConfigError, match="leave no channel"):
        SpcChannels(joints=[], acc=False)


def test_baseline_bundle_keeps_the_vibration_channel(reference) -> None:
    configs = {"preprocess": {"name": "spc_channels", "vibration": VIB},
               "projection": {"name": "pca", "n_components": 1},
               "chart": {"name": "xbar_r", "n": 5}}
    model = from_bundle(to_bundle(fit_model(reference, configs, "delta_drv90l")))
    rec = make_recording(2, "belt", seed=13, n_samples=600)
    assert model.preprocess.channel_names_[-1] == "vib_acc_z"
    fitted = SpcChannels(vibration=VIB).fit(reference)
    np.testing.assert_allclose(model.preprocess.transform(rec), fitted.transform(rec))


def test_vibration_option_files() -> None:
    cfg = compose(["preprocess=spc_vibration", "spc=vibration"])
    node = cfg.preprocess
    assert node.name == "spc_channels" and node.acc is True  # spc_channels beneath it
    acc_only = compose(["preprocess=spc_acc_vibration"]).preprocess
    assert acc_only.joints == [] and acc_only.vibration == node.vibration
    settings = parse_settings(cfg.spc)
    assert (settings.judge, settings.t2_threshold, settings.spe_threshold) == ("t2_spe", 40, 40)
    vib = OmegaConf.to_container(node["vibration"])
    assert SpcChannels(vibration=vib)._vibration == {"band_hz": [20.0, 50.0], "window": 25,
                                                     "order": 4}


@pytest.mark.parametrize(("vibration", "match"), [
    ({"band_hz": [0, 50], "window": 25}, "band_hz"),
    ({"band_hz": [50, 20], "window": 25}, "band_hz"),
    ({"band_hz": [20], "window": 25}, "band_hz"),
    ({"band_hz": "20-50", "window": 25}, "band_hz"),
    ({"band_hz": [20, 50], "window": 0}, "window: must be an integer >= 1"),
    ({"band_hz": [20, 50], "window": 2.5}, "window"),
    ({"band_hz": [20, 50], "window": 25, "order": 0}, "order"),
    ({"band_hz": [20, 50], "windw": 25}, "unknown key 'preprocess.vibration.windw'"),
    ([20, 50], "must be null or a mapping"),
])
def test_bad_vibration_settings_are_one_line_config_errors(vibration, match) -> None:
    with pytest.raises(ConfigError, match=match) as err:
        SpcChannels(vibration=vibration)
    assert "\n" not in str(err.value)


def test_band_beyond_nyquist_or_without_accelerometer(reference) -> None:
    with pytest.raises(ConfigError, match=r"inside \(0, 83.3333\) Hz.*6 ms") as err:
        SpcChannels(vibration={"band_hz": [20, 90], "window": 25}).fit(reference)
    assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="preprocess.acc=true"):
        SpcChannels(acc=False, vibration=VIB)
    slower = replace(reference, sample_time=0.05)  # Nyquist 10 Hz < 13 Hz
    with pytest.raises(ConfigError, match="Nyquist"):
        SpcChannels(vibration=VIB).fit(slower)


def test_spe_is_zero_when_the_components_span_every_channel(reference) -> None:
    from robodiag_spc.charts import T2SpeChart

    pre = SpcChannels(joints=[], vibration=VIB).fit(reference)  # 2 channels
    z = pre.transform(reference)
    pca = PcaProjection(n_components=2).fit(z)
    chart = T2SpeChart().fit(z, pca.components_)
    t2, spe = chart.statistics(pre.transform(make_recording(2, "belt", seed=15, n_samples=600)))
    assert chart.spe_limit_ == 0.0 and not (spe > chart.spe_limit_).any()
    assert (t2 > chart.t2_limit_).any()  # the belt's 11 Hz tone still shows in T2
