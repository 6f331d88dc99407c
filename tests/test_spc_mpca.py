"""Batch-level multiway PCA chart (chart 'mpca', spc.judge=mpca): limits, alarms, contributions."""

from __future__ import annotations

import numpy as np
import pytest
import robodiag_spc.plugin  # noqa: F401
from robodiag_spc.mpca import MpcaChart, block_means, f_limit
from robodiag_spc.settings import parse_settings
from test_spc_stages import config, run_baseline, run_detect
from test_spc_synth import make_recording

from robodiag.errors import ConfigError
from robodiag.recording import Recording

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
    assert set(summary["alarm_sources"]) <= {"mpca_t2", "mpca_spe"}
    assert summary["most_responsible_joint"] == 5
    assert summary["mpca"]["spe_limit"] > 0 and summary["mpca"]["n_components"] >= 1
    rows = res["files"]["spc_table.json"]["rows"]
    assert all(r["top_joint"] == 5 for r in rows[4:])
    assert all(r["alarm"].startswith("mpca_") for r in rows[4:])
    det = res["spc_detection"]
    assert (det["mpca_spe"][4:] > det["mpca_spe_limit"]).all()
    assert (det["mpca_spe"][:4] <= det["mpca_spe_limit"]).all()


def test_held_out_normal_cycles_raise_no_batch_alarm(baseline, tmp_path) -> None:
    res = run_detect(make_recording(20, seed=7), baseline, mpca_config(), tmp_path)
    assert res["summary"]["n_alarmed"] == 0 and res["summary"]["mpca"]["spe_alarmed"] == 0


def test_spc_settings_change_the_batch_limits_without_a_new_baseline(baseline, tmp_path) -> None:
    rec = make_recording(2, seed=7)
    loose = run_detect(rec, baseline, mpca_config(), tmp_path)["summary"]["mpca"]
    tight = run_detect(rec, baseline, mpca_config(**{"spc.mpca_alpha_spe": 0.9,
                                                     "spc.mpca_alpha_t2": 0.9}),
                       tmp_path)["summary"]["mpca"]
    assert tight["spe_limit"] < loose["spe_limit"] and tight["t2_limit"] < loose["t2_limit"]
