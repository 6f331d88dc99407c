"""Batch-level multiway PCA chart (chart 'mpca', spc.judge=mpca): limits, alarms, contributions."""

from __future__ import annotations

import numpy as np
import pytest
import robodiag_spc.plugin  # noqa: F401
from robodiag_spc.detection import batch_alarms, cusum, cusum_alarms, run_lengths
from robodiag_spc.mpca import MpcaChart, block_means, f_limit
from robodiag_spc.settings import parse_settings
from spc_support import config, run_baseline, run_detect

from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag.testing import synthetic_recording as make_recording

N_SAMPLES, N_CH = 240, 5


def cycles(n: int, seed: int) -> np.ndarray:
    """Cycles (n, samples, channels) that differ as a whole: 3 per-cycle factors + noise."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, N_SAMPLES)
    shapes = np.stack([np.sin(2 * np.pi * (k + 1) * t) for k in range(3)])  # (3, samples)
    mix = np.random.default_rng(99).standard_normal((3, N_CH))  # fixed per-channel loadings
    factors = rng.standard_normal((n, 3))
    between = np.einsum("ck,ks,kj->csj", factors, shapes, mix)
    return between + 0.3 * rng.standard_normal((n, N_SAMPLES, N_CH))


@pytest.fixture(scope="module")
def chart() -> MpcaChart:
    return MpcaChart(blocks=24, explained_variance=0.9).fit(cycles(30, seed=1))


def test_block_means_average_consecutive_samples() -> None:
    x = np.arange(2 * 7 * 1, dtype=float).reshape(2, 7, 1)
    edges = np.array([0, 3, 7])
    np.testing.assert_allclose(block_means(x, edges)[..., 0], [[1.0, 4.5], [8.0, 11.5]])


def test_in_distribution_cycles_pass_and_a_shifted_cycle_alarms(chart) -> None:
    held_out = cycles(50, seed=2)
    t2, spe = chart.statistics(held_out)
    assert (t2 <= chart.t2_limit_).all() and (spe <= chart.spe_limit_).all()
    shifted = held_out[:3].copy()
    shifted[:, :, 3] += 0.4  # a whole-cycle offset of channel 3 (noise sd 0.3 per sample)
    t2_s, spe_s = chart.statistics(shifted)
    assert (spe_s > chart.spe_limit_).all()
    shares = chart.contributions(shifted, t2_s > chart.t2_limit_, spe_s > chart.spe_limit_)
    np.testing.assert_allclose(shares.sum(axis=1), 1.0)
    assert (shares.argmax(axis=1) == 3).all()


def test_components_by_explained_variance_capped_below_the_cycles(chart) -> None:
    assert 1 <= chart.n_components_ <= 28
    assert chart.explained_variance_ratio_ >= 0.9
    ratio = chart.eigenvalues_ / chart.eigenvalues_.sum()
    assert ratio[: chart.n_components_ - 1].sum() < 0.9
    chart.set_limits(1.0, 0.999, 0.999)
    assert chart.n_components_ == 28  # all I−1 would leave no residual: capped at I−2
    chart.set_limits(0.9, 0.999, 0.999)


def test_t2_limit_is_the_f_limit_of_a_new_batch() -> None:
    from scipy.stats import f

    expected = 3 * (30**2 - 1) / (30 * 27) * f.ppf(0.99, 3, 27)
    assert f_limit(3, 30, 0.99) == pytest.approx(expected)


def test_leave_one_out_spe_limit_holds_its_confidence_on_new_cycles() -> None:
    """In-sample SPE of a 30-cycle model is too small for a new cycle; the limit is not."""
    rng = np.random.default_rng(5)
    ref = rng.standard_normal((30, 40, 3))
    chart = MpcaChart(blocks=40, explained_variance=0.5, alpha_spe=0.99).fit(ref)
    _, spe_new = chart.statistics(rng.standard_normal((4000, 40, 3)))
    rate = float((spe_new > chart.spe_limit_).mean())
    assert 0.002 < rate < 0.03
    _, spe_in = chart.statistics(ref)
    assert spe_in.mean() < 0.8 * spe_new.mean()  # why in-sample limits would be too tight


def test_run_lengths_count_consecutive_true_values() -> None:
    beyond = np.array([0, 1, 1, 0, 1, 1, 1, 0, 0, 1], dtype=bool)
    np.testing.assert_array_equal(run_lengths(beyond), [0, 1, 2, 0, 1, 2, 3, 0, 0, 1])


def test_batch_run_rule_needs_consecutive_cycles_unless_far_beyond() -> None:
    # ratios to the limits (both 1): a lone outlier at 1.5x (cycle 1), a pair of T2 then SPE
    # cycles (3, 4), a lone cycle at 5x (6), a run of three (8-10)
    t2 = np.array([0.2, 0.3, 0.1, 1.2, 0.4, 0.1, 0.2, 0.1, 1.1, 1.1, 1.1])
    spe = np.array([0.5, 1.5, 0.9, 0.8, 1.3, 0.7, 5.0, 0.6, 0.2, 1.4, 0.3])
    alarms = batch_alarms(t2, spe, 1.0, 1.0, 100, consecutive=2, immediate_factor=3.0)
    assert sorted({a["cycle"] for a in alarms}) == [4, 6, 9, 10]
    by_cycle = {a["cycle"]: a for a in alarms if a["source"] == "mpca_spe"}
    assert by_cycle[4]["reason"] == "2 consecutive cycle(s) beyond"  # T2 at 3, SPE at 4
    assert by_cycle[6]["reason"] == "5.0x its limit" and by_cycle[6]["sample"] == 99
    assert {a["source"] for a in alarms if a["cycle"] == 9} == {"mpca_t2", "mpca_spe"}
    assert [a["count"] for a in alarms if a["cycle"] == 10] == [3]
    alone = batch_alarms(t2, spe, 1.0, 1.0, 100, consecutive=1, immediate_factor=None)
    assert sorted({a["cycle"] for a in alone}) == [1, 3, 4, 6, 8, 9, 10]
    never_alone = batch_alarms(t2, spe, 1.0, 1.0, 100, consecutive=2, immediate_factor=None)
    assert sorted({a["cycle"] for a in never_alone}) == [4, 9, 10]
    # each statistic's record says why: T2 barely beyond rides on SPE far beyond
    both = batch_alarms(np.array([1.2]), np.array([5.0]), 1.0, 1.0, 10, 2, 3.0)
    assert {a["source"]: a["reason"] for a in both} == {
        "mpca_spe": "5.0x its limit", "mpca_t2": "the other statistic is far beyond its limit"}
    assert batch_alarms(np.empty(0), np.empty(0), 1.0, 1.0, 10, 2, 3.0) == []


def test_capped_cusum_accumulates_a_shift_not_a_lone_outlier() -> None:
    z = np.array([0.0, 9.0, 0.0, 0.5, 2.5, 2.5, 2.5, 2.5, 2.5, 2.5, -3.0, 0.0])
    sums = cusum(z, k=1.0, cap=3.0)
    # the outlier adds only the cap (3), then k drains it; the shift adds 1.5 per cycle
    np.testing.assert_allclose(sums, [0, 3, 2, 1.5, 3, 4.5, 6, 7.5, 9, 10.5, 6.5, 5.5])
    alarms = cusum_alarms(sums, 8.0, 100)
    assert [a["cycle"] for a in alarms] == [8, 9]
    assert alarms[0]["source"] == "mpca_cusum" and alarms[0]["sample"] == 99
    assert cusum(np.empty(0), 1.0, 3.0).size == 0


def test_cusum_scores_are_standardised_on_the_leave_one_out_spe(chart) -> None:
    loo = np.log(chart.loo_spe_[:, chart.n_components_ - 1])
    z = chart.spe_scores(np.exp(loo))
    np.testing.assert_allclose([z.mean(), z.std(ddof=1)], [0.0, 1.0], atol=1e-12)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"blocks": 0}, "mpca.blocks"),
    ({"blocks": 2.5}, "mpca.blocks"),
    ({"explained_variance": 0.0}, "mpca.explained_variance"),
    ({"explained_variance": 1.2}, "mpca.explained_variance"),
    ({"alpha_t2": 1.0}, "mpca.alpha_t2"),
    ({"alpha_spe": 0.2}, "mpca.alpha_spe"),
])
def test_bad_chart_settings_are_one_line_config_errors(kwargs, match) -> None:
    with pytest.raises(ConfigError, match=match) as err:
        MpcaChart(**kwargs)
    assert "\n" not in str(err.value)


def test_more_blocks_than_samples_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="mpca.blocks: 300 blocks for cycles of 240"):
        MpcaChart(blocks=300).fit(cycles(5, seed=1))


@pytest.mark.parametrize(("key", "value"), [
    ("mpca_explained_variance", 0), ("mpca_explained_variance", 2.0),
    ("mpca_alpha_t2", 1.5), ("mpca_alpha_spe", True),
    ("mpca_consecutive", 0), ("mpca_consecutive", 1.5), ("mpca_immediate_factor", 1.0),
    ("mpca_immediate_factor", "big"), ("mpca_cusum_h", 0), ("mpca_cusum_k", -1.0),
    ("mpca_cusum_cap", float("inf")), ("mpca_cusum_k", None),
])
def test_bad_spc_settings_are_one_line_config_errors(key, value) -> None:
    with pytest.raises(ConfigError, match=f"spc.{key}") as err:
        parse_settings({"judge": "mpca", key: value})
    assert "\n" not in str(err.value)


# ------------------------------------------------------------------ through the stages
@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    return run_baseline(make_recording(30, seed=1), config(), tmp_path_factory.mktemp("b"))


def mpca_config(**extra):
    return config(**{"spc.judge": "mpca", **extra})


def test_judge_mpca_alarms_friction_names_joint_5_and_passes_normal(baseline, tmp_path) -> None:
    mixed = Recording.concat([make_recording(4, seed=7),
                              make_recording(4, "friction", severity=0.1, seed=8)])
    res = run_detect(mixed, baseline, mpca_config(), tmp_path)
    summary = res["summary"]
    assert summary["alarmed_cycles"] == [4, 5, 6, 7]
    assert set(summary["alarm_sources"]) <= {"mpca_t2", "mpca_spe", "mpca_cusum"}
    assert summary["most_responsible_joint"] == 5
    assert summary["mpca"]["spe_limit"] > 0 and summary["mpca"]["n_components"] >= 1
    rows = res["files"]["spc_table.json"]["rows"]
    assert all(r["top_joint"] == 5 for r in rows[4:])
    assert all(r["alarm"].startswith("mpca_") for r in rows[4:])
    det = res["spc_detection"]
    assert (det["mpca_spe"][4:] > det["mpca_spe_limit"]).all()
    assert (det["mpca_spe"][:4] <= det["mpca_spe_limit"]).all()
    # the CUSUM stays low on normal cycles, gains the cap (3) per friction cycle, passes h = 8
    assert (det["mpca_cusum"][:4] < 1.0).all()
    np.testing.assert_allclose(np.diff(det["mpca_cusum"][3:]), 3.0)
    assert (det["mpca_cusum"][6:] > 8.0).all()
    assert all(r["mpca_cusum"] == round(float(v), 2) for r, v in zip(rows, det["mpca_cusum"],
                                                                     strict=True))
    spe_axes = res["files"]["mpca_chart.png"].axes[1]  # the batch chart: one point per cycle
    limit_line = [ln for ln in spe_axes.lines if ln.get_label().startswith("limit")][0]
    assert limit_line.get_ydata()[0] == pytest.approx(det["mpca_spe_limit"])
    marked = [c for c in spe_axes.collections if c.get_label().startswith("beyond, alarmed")][0]
    np.testing.assert_allclose(marked.get_offsets()[:, 0], [4, 5, 6, 7])
    cusum_axes = res["files"]["mpca_chart.png"].axes[2]
    np.testing.assert_allclose(cusum_axes.lines[0].get_ydata(), det["mpca_cusum"])


def test_held_out_normal_cycles_raise_no_batch_alarm(baseline, tmp_path) -> None:
    res = run_detect(make_recording(20, seed=7), baseline, mpca_config(), tmp_path)
    assert res["summary"]["n_alarmed"] == 0 and res["summary"]["mpca"]["spe_beyond_cycles"] == 0


def test_spc_settings_change_the_batch_limits_without_a_new_baseline(baseline, tmp_path) -> None:
    rec = make_recording(2, seed=7)
    loose = run_detect(rec, baseline, mpca_config(), tmp_path)["summary"]["mpca"]
    tight = run_detect(rec, baseline, mpca_config(**{"spc.mpca_alpha_spe": 0.9,
                                                     "spc.mpca_alpha_t2": 0.9}),
                       tmp_path)["summary"]["mpca"]
    assert tight["spe_limit"] < loose["spe_limit"] and tight["t2_limit"] < loose["t2_limit"]
