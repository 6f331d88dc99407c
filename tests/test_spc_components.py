"""SPC components: the 19 channels, PCA, time-varying Xbar-R limits, T²/SPE and contributions."""

from __future__ import annotations

import numpy as np
import pytest
import robodiag_spc.plugin  # noqa: F401
from robodiag_spc.charts import T2SpeChart, XbarRChart, sliding_groups
from robodiag_spc.preprocess import SpcChannels
from robodiag_spc.projection import PcaProjection
from spc_support import explicit_channels

from robodiag.errors import ConfigError, DataError
from robodiag.registry import create
from robodiag.testing import SAMPLE_TIME as DT
from robodiag.testing import synthetic_recording as make_recording


@pytest.fixture(scope="module")
def reference():
    return make_recording(10, seed=11, n_samples=600)


def test_spc_channels_are_the_19_error_channels(reference) -> None:
    pre = create("preprocess", "spc_channels").fit(reference)
    assert len(pre.channel_names_) == 19
    assert pre.channel_names_[:2] == ["q_err_1", "q_err_2"] and pre.channel_names_[-1] == "acc_z"
    raw = pre.errors(reference)
    q_err_3 = reference.channel("q_cmd_3") - reference.channel("q_fb_3")
    np.testing.assert_allclose(raw[:, :, 2], q_err_3)
    np.testing.assert_allclose(raw[:, :, 8], np.gradient(q_err_3, DT, axis=1))
    tau = reference.channel("tau_fb_5")
    np.testing.assert_allclose(raw[:, :, 16], tau.mean(axis=0) - tau)
    np.testing.assert_allclose(raw[:, :, 18], reference.channel("acc_z"))
    z = pre.transform(reference).reshape(-1, 19)
    np.testing.assert_allclose(z.mean(axis=0), 0.0, atol=1e-9)
    np.testing.assert_allclose(z.std(axis=0), 1.0, rtol=1e-9)


def test_velocity_from_channels_and_joint_selection(reference) -> None:
    pre = SpcChannels(joints=[2, 5], velocity="channels", acc=False).fit(reference)
    assert pre.channel_names_ == ["q_err_2", "q_err_5", "qd_err_2", "qd_err_5", "tau_err_2",
                                  "tau_err_5"]
    raw = pre.errors(reference)
    np.testing.assert_allclose(raw[:, :, 3],
                               reference.channel("qd_cmd_5") - reference.channel("qd_fb_5"))


def test_spc_channels_errors(reference) -> None:
    with pytest.raises(ConfigError, match="velocity"):
        SpcChannels(velocity="numeric")
    pre = SpcChannels().fit(reference)
    short = make_recording(2, seed=1, n_samples=500)
    with pytest.raises(DataError, match="500 samples per cycle, the normal reference 600"):
        pre.transform(short)
    missing = reference.select_channels([n for n in reference.channel_names if n != "tau_fb_4"])
    with pytest.raises(DataError, match="lacks channel\\(s\\) tau_fb_4"):
        pre.transform(missing)
    with pytest.raises(DataError, match="not fitted"):
        SpcChannels().transform(reference)


def test_pca_matches_svd_and_explained_variance_choice() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4000, 5)) @ np.diag([5.0, 3.0, 1.0, 0.5, 0.1]) @ np.linalg.qr(
        rng.normal(size=(5, 5)))[0]
    pca = PcaProjection(n_components=2).fit(x.reshape(40, 100, 5))
    _, sing, vt = np.linalg.svd(x - x.mean(axis=0), full_matrices=False)
    np.testing.assert_allclose(np.abs(pca.components_), np.abs(vt[:2]), atol=1e-8)
    np.testing.assert_allclose(pca.eigenvalues_, sing**2 / len(x), rtol=1e-8)
    assert pca.transform(x.reshape(40, 100, 5)).shape == (40, 100, 2)
    ratios = np.cumsum(pca.eigenvalues_) / pca.eigenvalues_.sum()
    chosen = PcaProjection(explained_variance=float(ratios[2]) - 1e-6).fit(x)
    assert chosen.n_components_ == 3
    with pytest.raises(ConfigError, match="6 components"):
        PcaProjection(n_components=6).fit(x)


def test_sliding_groups_equal_explicit_windows() -> None:
    rng = np.random.default_rng(1)
    y = rng.normal(size=(3, 40, 2))
    mean, rng_ = sliding_groups(y, 4)
    for g in range(37):
        win = y[:, g : g + 4]
        np.testing.assert_allclose(mean[:, g], win.mean(axis=1))
        np.testing.assert_allclose(rng_[:, g], win.max(axis=1) - win.min(axis=1))


def test_xbar_r_limits_on_a_hand_example() -> None:
    # two reference cycles, groups of n=2: group means and ranges by hand
    y = np.array([[0.0, 2.0, 2.0], [2.0, 2.0, 6.0]])[:, :, None]
    chart = XbarRChart(n=2).fit(y)
    np.testing.assert_allclose(chart.center_[:, 0], [(1 + 2) / 2, (2 + 4) / 2])
    np.testing.assert_allclose(chart.rbar_[:, 0], [(2 + 0) / 2, (0 + 4) / 2])
    np.testing.assert_allclose(chart.ucl_[:, 0], chart.center_[:, 0] + 1.880 * chart.rbar_[:, 0],
                               atol=1e-3)
    np.testing.assert_allclose(chart.r_ucl_[:, 0], 3.267 * chart.rbar_[:, 0], atol=1e-3)
    np.testing.assert_allclose(chart.sigma_, 1.880 * chart.rbar_ / 3, atol=1e-3)
    xbar, r = chart.groups(np.array([[[1.5], [1.5], [14.0]]]))
    out_x, out_r = chart.beyond(xbar, r)
    assert out_x[0, :, 0].tolist() == [False, True] and out_r[0, :, 0].tolist() == [False, True]
    with pytest.raises(ConfigError, match="2..10"):
        create("chart", "xbar_r", n=12)


def test_t2_spe_limits_and_contributions_name_the_deviating_channel() -> None:
    rng = np.random.default_rng(2)
    base = np.sin(np.linspace(0, 6, 300))[None, :, None] * np.array([3.0, 2.0, 1.0, 0.5])
    ref = base + rng.normal(0, 0.1, size=(30, 300, 4))
    pca = PcaProjection(n_components=1).fit(ref)
    chart = T2SpeChart(alpha=0.99).fit(ref, pca.components_)
    t2, spe = chart.statistics(ref)
    assert 0.975 < (spe <= chart.spe_limit_).mean() < 0.999
    assert 0.975 < (t2 <= chart.t2_limit_).mean() < 0.999
    test = base + rng.normal(0, 0.1, size=(2, 300, 4))
    test[1, 100:200, 2] += 1.0
    t2, spe = chart.statistics(test)
    shares = chart.contributions(test, t2 > chart.t2_limit_, spe > chart.spe_limit_)
    np.testing.assert_allclose(shares.sum(axis=1), 1.0)
    assert shares[1].argmax() == 2 and shares[1, 2] > 0.5  # smearing spreads the rest
    assert (spe[1, 100:200] > chart.spe_limit_).mean() > 0.9


@pytest.mark.parametrize("velocity", ["from_angles", "channels"])
def test_transform_equals_the_channels_written_out(reference, velocity) -> None:
    from dataclasses import replace

    pre = SpcChannels(joints=[1, 2, 3, 4, 5], velocity=velocity).fit(reference)
    rec = make_recording(3, "belt", seed=12, n_samples=600)
    expected = explicit_channels(pre, rec)
    np.testing.assert_allclose(pre.transform(rec), expected, rtol=1e-9, atol=1e-9)
    pca = PcaProjection(n_components=2).fit(pre.transform(reference))
    np.testing.assert_allclose(pca.transform(pre.transform(rec)),
                               (expected - pca.mean_) @ pca.components_.T, atol=1e-9)
    # NaN/inf in a channel the model does not read (joint 6; qd_fb from angles) does not leak
    data = rec.data.copy()
    data[:, 10, rec.index("q_cmd_6")] = np.nan
    data[1, 20, rec.index("tau_fb_6")] = np.inf
    if velocity == "from_angles":
        data[2, 30, rec.index("qd_fb_3")] = np.nan
    np.testing.assert_allclose(pre.transform(replace(rec, data=data)), expected,
                               rtol=1e-9, atol=1e-9)
    # a float32 recording gives the channels of its float64 values (converted cycle by cycle)
    as32 = replace(rec, data=rec.data.astype(np.float32))
    up = replace(rec, data=as32.data.astype(np.float64))
    np.testing.assert_allclose(pre.transform(as32), explicit_channels(pre, up), rtol=1e-9,
                               atol=1e-9)
    data = rec.data.copy()
    data[1, 7, rec.index("tau_fb_2")] = np.inf
    with pytest.raises(DataError, match="channel 'tau_fb_2' has 1 NaN/inf values \\(first at "
                       "cycle 1, sample 7\\)"):
        pre.transform(replace(rec, data=data))


@pytest.mark.parametrize(("joints", "velocity"), [(None, "from_angles"), (None, "channels"),
                                                ([1, 3, 4], "from_angles"), ([], "from_angles")])
def test_mixing_product_in_blocks_is_the_full_product(reference, joints, velocity) -> None:
    """The product per block of the mixing matrix leaves out exact zeros only: same bits."""
    from robodiag_spc.preprocess import _product, product_blocks

    pre = SpcChannels(joints=joints, velocity=velocity).fit(reference)
    w = pre._mixing(reference, pre.joints_, pre.tau_ref_, pre.scale_, pre.shift_).w
    blocks = product_blocks(w)
    covered = np.zeros(w.shape, dtype=bool)
    for rows, cols in blocks:
        covered[rows, cols] = True
    assert (covered | (w == 0)).all()  # every non-zero is inside a block
    assert sum(c.stop - c.start for _, c in blocks) == w.shape[1]  # columns split, in order
    if joints is None:  # q/qd, tau/acc: fewer multiply-adds than the full product
        assert sum((r.stop - r.start) * (c.stop - c.start) for r, c in blocks) < w.size / 2
    x = reference.data.reshape(-1, reference.data.shape[-1])
    got = np.empty((x.shape[0], w.shape[1]))
    _product(x, w, blocks, got)
    np.testing.assert_array_equal(got, x @ w)
    assert product_blocks(np.zeros((4, 3))) == ((slice(4, 4), slice(0, 3)),)
    _product(x[:, :4], np.zeros((4, 3)), product_blocks(np.zeros((4, 3))), got[:, :3])
    assert not got[:, :3].any()


def test_xbar_sigma_from_the_spread_of_reference_cycles() -> None:
    from robodiag_spc.vibration import centred_mean  # the groups' variance is smoothed by it

    np.testing.assert_allclose(centred_mean(np.arange(6.0)[None, :, None], 3)[0, :, 0],
                               [1.0, 1.0, 2.0, 3.0, 4.0, 4.0])
    rng = np.random.default_rng(5)
    # cycles differ by a constant offset of sd 0.5; within a cycle only tiny noise
    y = (rng.normal(0, 0.5, size=(400, 1, 1)) + rng.normal(0, 0.01, size=(400, 200, 1)))
    by_range = XbarRChart(n=5).fit(y)
    by_cycles = XbarRChart(n=5, sigma="cycles", smooth=9).fit(y)
    assert np.median(by_range.sigma_) < 0.02  # within-group ranges miss the cycle spread
    np.testing.assert_allclose(by_cycles.sigma_, 0.5, rtol=0.1)
    np.testing.assert_allclose(by_cycles.ucl_ - by_cycles.center_, 3 * by_cycles.sigma_)
    with pytest.raises(ConfigError, match="chart.sigma"):
        create("chart", "xbar_r", sigma="pooled")


@pytest.mark.parametrize("vibration", [None, {"band_hz": [9.0, 13.0], "window": 25}])
def test_scan_in_chunks_equals_the_whole_recording_at_once(vibration) -> None:
    """scan() builds the channels SCAN_CHUNK cycles at a time; 19 cycles = 4 x 4 + 3."""
    from robodiag_spc.detection import SCAN_CHUNK, scan
    from robodiag_spc.model import fit_model

    configs = {"preprocess": {"name": "spc_channels", "vibration": vibration},
               "projection": {"name": "pca", "n_components": 2},
               "chart": {"name": "xbar_r", "n": 5}}
    model = fit_model(make_recording(10, seed=11, n_samples=600), configs, "delta_drv90l")
    rec = make_recording(19, "friction", severity=0.3, seed=13, n_samples=600)
    assert SCAN_CHUNK < rec.n_cycles and rec.n_cycles % SCAN_CHUNK
    got = scan(model, rec)
    z = model.preprocess.transform(rec)
    np.testing.assert_allclose(got.y, model.projection.transform(z), rtol=1e-12, atol=1e-12)
    t2_chart, mpca = model.t2_spe, model.mpca
    t2, spe = t2_chart.statistics(z)
    # the scan takes the T² scores from the PCA scores: equal up to rounding
    np.testing.assert_allclose(got.t2, t2, rtol=1e-12, atol=1e-12 * t2.max())
    np.testing.assert_allclose(got.spe, spe, rtol=1e-12, atol=1e-12 * spe.max())
    np.testing.assert_allclose(got.contributions, t2_chart.contributions(
        z, t2 > t2_chart.t2_limit_, spe > t2_chart.spe_limit_), rtol=1e-10, atol=1e-12)
    b_t2, b_spe = mpca.statistics(z)
    np.testing.assert_allclose(got.batch_t2, b_t2, rtol=1e-12)
    np.testing.assert_allclose(got.batch_spe, b_spe, rtol=1e-12)
    np.testing.assert_allclose(got.batch_contributions, mpca.contributions(
        z, b_t2 > mpca.t2_limit_, b_spe > mpca.spe_limit_), rtol=1e-10, atol=1e-12)
    assert (got.batch_spe[10:] > mpca.spe_limit_).any()  # the comparison covers alarmed cycles
    batch_only = scan(model, rec, sample_contributions=False)
    assert batch_only.contributions is None
    np.testing.assert_array_equal(batch_only.batch_contributions, got.batch_contributions)
    scores_only = scan(model, rec, charts=False)  # straight from the raw samples
    np.testing.assert_allclose(scores_only.y, got.y, rtol=0, atol=1e-10 * np.abs(got.y).max())
    assert scores_only.t2 is None and scores_only.batch_spe is None


@pytest.mark.parametrize(("velocity", "n_samples"),
                         [("from_angles", 600), ("from_angles", 2), ("channels", 600)])
def test_scores_from_raw_samples_equal_the_projected_channels(velocity, n_samples) -> None:
    """The mixing folded into the loadings gives the scores of the built channels."""
    pre = SpcChannels(velocity=velocity).fit(make_recording(6, seed=21, n_samples=n_samples))
    rec = make_recording(11, "friction", seed=22, n_samples=n_samples)
    loadings = np.random.default_rng(3).standard_normal((2, len(pre.channel_names_)))
    want = pre.transform(rec) @ loadings.T
    got = pre.scores(rec, loadings)
    assert got.shape == (11, n_samples, 2)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())
    if velocity == "from_angles" and n_samples > 2:  # unread channels do not leak, read ones do
        from dataclasses import replace

        data = rec.data.copy()
        data[3, 10, rec.index("qd_fb_3")] = np.nan
        np.testing.assert_allclose(pre.scores(replace(rec, data=data), loadings), got,
                                   rtol=0, atol=1e-10 * np.abs(want).max())
        data[9, 7, rec.index("tau_fb_2")] = np.inf
        with pytest.raises(DataError, match="channel 'tau_fb_2' has 1 NaN/inf values \\(first "
                           "at cycle 9, sample 7\\)"):
            pre.scores(replace(rec, data=data), loadings)


@pytest.mark.parametrize("n_samples", [2, 3])
def test_shortest_cycles_match_np_gradient(n_samples) -> None:
    ref = make_recording(6, seed=21, n_samples=n_samples)
    pre = SpcChannels().fit(ref)
    rec = make_recording(2, seed=22, n_samples=n_samples)
    np.testing.assert_allclose(pre.transform(rec), explicit_channels(pre, rec), rtol=1e-9,
                               atol=1e-9)


def test_scan_of_few_cycles_and_a_bad_value_in_a_later_chunk() -> None:
    from dataclasses import replace

    from robodiag_spc.detection import SCAN_CHUNK, scan
    from robodiag_spc.model import fit_model

    configs = {"preprocess": {"name": "spc_channels"}, "projection": {"name": "pca"},
               "chart": {"name": "xbar_r", "n": 5}}
    model = fit_model(make_recording(10, seed=11, n_samples=600), configs, "delta_drv90l")
    for n in (1, 3):  # fewer cycles than a chunk
        rec = make_recording(n, seed=30 + n, n_samples=600)
        got = scan(model, rec)
        np.testing.assert_allclose(got.y, model.projection.transform(
            model.preprocess.transform(rec)), rtol=1e-12, atol=1e-12)
        assert got.batch_spe.shape == (n,)
    none = scan(model, replace(rec, data=rec.data[:0]))  # no cycle: empty series, no error
    assert none.batch_t2.shape == (0,) and none.batch_contributions.shape == (0, 19)
    assert none.t2.shape == (0, 600)
    rec = make_recording(SCAN_CHUNK + 2, seed=40, n_samples=600)
    data = rec.data.copy()
    data[SCAN_CHUNK + 1, 17, rec.index("q_fb_4")] = np.nan
    with pytest.raises(DataError, match=f"channel 'q_fb_4' has 1 NaN/inf values \\(first at "
                       f"cycle {SCAN_CHUNK + 1}, sample 17\\)"):
        scan(model, replace(rec, data=data))


def test_channels_that_overflow_are_a_data_error(reference) -> None:
    from dataclasses import replace

    pre = SpcChannels().fit(reference)
    rec = make_recording(2, seed=12, n_samples=600)
    data = rec.data.copy()
    data[1, 5, rec.index("q_cmd_2")], data[1, 5, rec.index("q_fb_2")] = 1e308, -1e308
    with pytest.raises(DataError, match="cycle 1 overflows in the SPC channels"):
        pre.transform(replace(rec, data=data))
