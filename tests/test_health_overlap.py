"""JAEI/JTI overlap index (paper 001 Eqs. 14-17): the overlap area of two normal distributions."""

from __future__ import annotations

import numpy as np
import pytest
import robodiag_health.plugin  # noqa: F401
from robodiag_health.overlap import overlap

from robodiag.errors import ConfigError, DataError
from robodiag.registry import create


def numeric_overlap(mo: float, mc: float, sigma: float) -> float:
    """Area under min(pdf_o, pdf_c), integrated on a fine grid."""
    from scipy.stats import norm

    x = np.linspace(min(mo, mc) - 10 * sigma, max(mo, mc) + 10 * sigma, 200_001)
    return float(np.trapezoid(np.minimum(norm.pdf(x, mo, sigma), norm.pdf(x, mc, sigma)), x))


@pytest.mark.parametrize("mo, mc, sigma", [(0.0, 0.0, 1.0), (0.0, 0.5, 1.0), (1.0, -2.0, 0.7),
                                           (3e-3, 1e-3, 1e-3), (5.0, 5.0 + 8.0, 2.0)])
def test_overlap_is_the_area_shared_by_two_normals(mo, mc, sigma):
    assert overlap(mo, sigma, mc) == pytest.approx(numeric_overlap(mo, mc, sigma), abs=1e-6)


def test_overlap_is_symmetric_and_decreasing():
    gaps = np.linspace(0, 6, 61)
    values = overlap(np.zeros_like(gaps), np.ones_like(gaps), gaps)
    assert values[0] == 1.0 and (np.diff(values) < 0).all()
    np.testing.assert_allclose(values, overlap(np.zeros_like(gaps), 1.0, -gaps))
    assert overlap(0.0, 1.0, 2.0) == pytest.approx(0.3173105, abs=1e-6)  # 2 Phi(-1)


def test_zero_sigma_means_identical_or_disjoint():
    assert overlap(1.0, 0.0, 1.0) == 1.0 and overlap(1.0, 0.0, 1.1) == 0.0


def test_index_averages_over_each_joints_samples():
    rng = np.random.default_rng(3)
    mean, sigma = rng.normal(size=(40, 3)), rng.uniform(0.5, 2.0, (40, 3))
    current = mean + rng.normal(size=(40, 3))
    index = create("index", "overlap").fit(mean, sigma)
    expected = overlap(mean, sigma, current)
    np.testing.assert_allclose(index.index(current), expected.mean(axis=0))
    mask = np.zeros((40, 3), bool)
    mask[:10, 0], mask[10:25, 1], mask[25:, 2] = True, True, True
    got = index.index(current, mask)
    np.testing.assert_allclose(got, [expected[:10, 0].mean(), expected[10:25, 1].mean(),
                                     expected[25:, 2].mean()])


def test_sigma_floor_bounds_sigma():
    index = create("index", "overlap", sigma_floor=1.0).fit(np.zeros((2, 1)), np.array([[0.0],
                                                                                         [3.0]]))
    np.testing.assert_allclose(index.sigma_[:, 0], [1.0, 3.0])
    np.testing.assert_allclose(index.overlaps(np.full((2, 1), 2.0))[:, 0],
                               [overlap(0, 1.0, 2.0), overlap(0, 3.0, 2.0)])


def test_bad_shapes_and_values_are_data_errors():
    index = create("index", "overlap").fit(np.zeros((5, 2)), np.ones((5, 2)))
    with pytest.raises(DataError, match=r"current mean has shape \(4, 2\).*\(5, 2\)"):
        index.index(np.zeros((4, 2)))
    with pytest.raises(DataError, match="NaN or inf"):
        index.index(np.full((5, 2), np.nan))
    with pytest.raises(DataError, match="select at least one sample per joint"):
        index.index(np.zeros((5, 2)), np.array([[True, False]] * 5))
    with pytest.raises(DataError, match="sigma < 0"):
        create("index", "overlap").fit(np.zeros((5, 2)), -np.ones((5, 2)))
    for floor in (-1.0, np.nan, np.inf):
        with pytest.raises(DataError, match="sigma_floor must be finite and >= 0"):
            create("index", "overlap", sigma_floor=floor).fit(np.zeros((5, 2)), np.ones((5, 2)))
    with pytest.raises(ConfigError, match="wrong type for 'sigma_floor'"):
        create("index", "overlap", sigma_floor="big")


def test_relative_floor_scales_with_each_joints_own_signal():
    mean = np.array([[1.0, 10.0], [-1.0, 10.0], [3.0, -30.0]])
    mask = np.array([[True, True], [True, True], [False, True]])  # joint 1 judged on 2 samples
    index = create("index", "overlap", relative_floor=0.1).fit(mean, np.full((3, 2), 1e-3), mask)
    rms = [1.0, np.sqrt((100 + 100 + 900) / 3)]  # RMS of the original mean over own samples
    np.testing.assert_allclose(index.sigma_, np.broadcast_to(0.1 * np.array(rms), (3, 2)))
    # a unit with a 10x larger signal needs a 10x larger deviation for the same index
    small = create("index", "overlap", relative_floor=0.1).fit(mean, np.zeros((3, 2)), mask)
    large = create("index", "overlap", relative_floor=0.1).fit(10 * mean, np.zeros((3, 2)), mask)
    np.testing.assert_allclose(small.index(mean + 0.05, mask), large.index(10 * mean + 0.5, mask))
    with pytest.raises(DataError, match="relative_floor must be finite and >= 0"):
        create("index", "overlap", relative_floor=-0.1).fit(mean, np.ones((3, 2)))
