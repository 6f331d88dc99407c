"""FPDE interval filter: in-bounds ratio, lambda threshold, characteristic values."""

from __future__ import annotations

import numpy as np
import pytest
from robodiag_fpde.interval_filter import interval_index

from robodiag.errors import ConfigError, DataError
from robodiag.registry import create


def flat(cycles=2, samples=100, variables=3):
    values = np.zeros((cycles, samples, variables))
    lower = -np.ones((samples, variables))
    return values, lower, -lower


def test_ratio_fault_and_characteristic_value_of_the_farthest_sample():
    values, lower, upper = flat()
    values[0, 12, 1] = 1.5   # interval 2 (samples 10..19), var 1: outside by 0.5
    values[0, 15, 1] = -3.0  # outside by 2.0: the characteristic value
    values[1, 99, 2] = 1.01  # last sample of the last interval
    f = create("filter", "interval", n_intervals=10).fit(100)
    out = f.apply(values, lower, upper)
    assert out["ratio"].shape == (2, 10, 3)
    assert out["ratio"][0, 1, 1] == pytest.approx(0.8)
    assert out["faulty"].sum() == 2
    assert out["faulty"][0, 1, 1] and out["faulty"][1, 9, 2]
    assert out["ci"][0, 1, 1] == 15 and out["cv"][0, 1, 1] == -3.0
    assert out["deviation"][0, 1, 1] == pytest.approx(2.0)
    assert out["ci"][1, 9, 2] == 99
    assert out["ci"][0, 0, 0] == -1 and np.isnan(out["cv"][0, 0, 0])


def test_lambda_below_one_tolerates_a_few_outliers():
    values, lower, upper = flat(cycles=1)
    values[0, 3, 0] = 2.0  # one sample of ten outside: Pr = 0.9
    strict = create("filter", "interval", n_intervals=10, threshold=1.0).fit(100)
    lenient = create("filter", "interval", n_intervals=10, threshold=0.9).fit(100)
    assert strict.apply(values, lower, upper)["faulty"][0, 0, 0]
    assert not lenient.apply(values, lower, upper)["faulty"][0, 0, 0]


def test_uneven_intervals_nan_and_ignored_samples():
    idx, valid = interval_index(103, 10)
    assert valid.sum() == 103 and set(idx[valid]) == set(range(103))
    values, lower, upper = flat(cycles=1, samples=103)
    values[0, 50, 0] = np.nan
    values[0, 80, 1] = 5.0
    ignore = np.zeros_like(values, dtype=bool)
    ignore[0, 80, 1] = True
    out = create("filter", "interval", n_intervals=10).fit(103).apply(values, lower, upper, ignore)
    j = int(np.flatnonzero(idx[valid.any(axis=1)].max(axis=1) >= 50)[0])
    assert out["faulty"][0, j, 0] and out["ci"][0, j, 0] == 50  # NaN is never within bounds
    assert not out["faulty"][0, :, 1].any()


def test_skipped_intervals_keep_their_ratio_but_are_never_faulty():
    values, lower, upper = flat(cycles=1)
    values[0, 12, 0] = 2.0  # interval 2
    values[0, 55, 1] = 2.0  # interval 6
    skip = np.zeros(10, dtype=bool)
    skip[1] = True
    out = create("filter", "interval", n_intervals=10).fit(100).apply(values, lower, upper,
                                                                      skip=skip)
    assert out["ratio"][0, 1, 0] == pytest.approx(0.9)
    assert not out["faulty"][0, 1].any() and out["ci"][0, 1, 0] == -1
    assert np.isnan(out["cv"][0, 1, 0]) and out["deviation"][0, 1, 0] == 0.0
    assert out["faulty"][0, 5, 1] and out["ci"][0, 5, 1] == 55


def test_filter_config_and_length_errors():
    with pytest.raises(ConfigError, match="threshold"):
        create("filter", "interval", threshold=1.5).fit(100)
    with pytest.raises(ConfigError, match=r"filter.n_intervals must be >= 1, got 0"):
        create("filter", "interval", n_intervals=0).fit(100)
    with pytest.raises(DataError, match="fewer than filter.n_intervals"):
        create("filter", "interval", n_intervals=20).fit(10)
    values, lower, upper = flat(samples=50)
    f = create("filter", "interval", n_intervals=10).fit(100)
    with pytest.raises(DataError, match="50 samples per cycle, the bounds 100"):
        f.apply(values, lower[:50], upper[:50])


def test_equal_intervals_read_as_blocks_give_what_the_padded_layout_gives():
    rng = np.random.default_rng(4)
    values = rng.normal(size=(3, 400, 5))
    values[1, 17, 2] = np.nan
    lower, upper = -np.full((400, 5), 1.5), np.full((400, 5), 1.5)
    ignore = rng.random((3, 400, 5)) < 0.05
    blocks = create("filter", "interval", n_intervals=8).fit(400)
    padded = create("filter", "interval", n_intervals=8).fit(400)
    assert blocks.equal_
    padded.equal_ = False  # the layout of intervals of unequal length
    for key, value in blocks.apply(values, lower, upper, ignore).items():
        assert np.array_equal(value, padded.apply(values, lower, upper, ignore)[key],
                              equal_nan=True), key
    mask = rng.random((3, 400, 5)) < 0.01
    assert np.array_equal(blocks.any_within(mask), padded.any_within(mask))
    assert blocks.any_within(mask).shape == (3, 8, 5)
