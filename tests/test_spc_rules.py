"""Nelson / Western Electric rule conventions on hand-made series, and the loop oracle.

`loop_nelson` is a straightforward per-point implementation of the Minitab definitions; it is
the oracle of the randomized equivalence test and the baseline of tests/bench_spc.py.
"""

from __future__ import annotations

import numpy as np
import pytest
import robodiag_spc.plugin  # noqa: F401  (registers the components)
from robodiag_spc.constants import xbar_r_constants
from robodiag_spc.rules import NelsonRules, WesternElectricRules
from spc_support import loop_nelson

from robodiag.errors import ConfigError, DataError
from robodiag.registry import create

# A2, D3, D4 of the standard table (e.g. Montgomery, Appendix VI)
STANDARD_TABLE = {
    2: (1.880, 0.000, 3.267), 3: (1.023, 0.000, 2.574), 4: (0.729, 0.000, 2.282),
    5: (0.577, 0.000, 2.114), 6: (0.483, 0.000, 2.004), 7: (0.419, 0.076, 1.924),
    8: (0.373, 0.136, 1.864), 9: (0.337, 0.184, 1.816), 10: (0.308, 0.223, 1.777),
}


def flagged(rule: int, values, center=0.0, sigma=1.0, **params) -> list[int]:
    flags = NelsonRules(**params).flags(np.asarray(values, float), center, sigma)
    return np.flatnonzero(flags[rule]).tolist()


# ------------------------------------------------------------------------ conventions
def test_rule1_strict_beyond_three_sigma() -> None:
    assert flagged(1, [3.0, -3.0, 3.01, -3.01, 0.0]) == [2, 3]


def test_rule2_eleven_same_side_flags_ninth_to_eleventh() -> None:
    assert flagged(2, [0.5] * 11) == [8, 9, 10]
    assert flagged(2, [-0.5] * 11) == [8, 9, 10]


def test_rule2_centre_line_point_breaks_the_run() -> None:
    assert flagged(2, [0.5] * 8 + [0.0] + [0.5] * 8) == []
    assert flagged(2, [0.5] * 8 + [0.0] + [0.5] * 9) == [17]
    # a time-varying centre: values on the centre line at each sample break it too
    centre = np.linspace(-1, 1, 17)
    values = centre + 0.5
    values[8] = centre[8]
    assert flagged(2, values, centre) == []


def test_rule3_tie_breaks_trend() -> None:
    assert flagged(3, [1, 2, 3, 4, 5, 6]) == [5]
    assert flagged(3, [1, 2, 3, 4, 5, 6, 7]) == [5, 6]
    assert flagged(3, [6, 5, 4, 3, 2, 1]) == [5]
    assert flagged(3, [1, 2, 3, 3, 4, 5, 6]) == []
    assert flagged(3, [1, 2, 3, 3, 4, 5, 6, 7, 8]) == [8]


def test_rule4_tie_breaks_alternation() -> None:
    zigzag = [0.1 * (-1) ** i for i in range(14)]
    assert flagged(4, zigzag) == [13]
    assert flagged(4, zigzag + [0.1]) == [13, 14]
    tied = list(zigzag)
    tied[7] = tied[6]
    assert flagged(4, tied) == []
    assert flagged(4, zigzag[:13]) == []


def test_rule5_flags_only_points_beyond_two_sigma() -> None:
    assert flagged(5, [2.5, 2.5, 0.0]) == [1]
    assert flagged(5, [2.5, 0.0, 2.5]) == [2]
    assert flagged(5, [2.5, 0.0, 0.0, 2.5]) == []
    assert flagged(5, [2.5, -2.5, 0.0]) == []  # opposite sides
    assert flagged(5, [2.0, 2.0, 2.0]) == []  # strict
    assert flagged(5, [-2.5, 0.0, -2.1, 0.0]) == [2]


def test_rule6_flags_only_points_beyond_one_sigma() -> None:
    assert flagged(6, [1.5, 1.5, 0.5, 1.5, 1.5]) == [4]
    assert flagged(6, [1.5, 1.5, 1.5, 1.5, 0.5]) == [3]
    assert flagged(6, [1.5, 1.5, 1.5, 0.5, 0.5, 1.5]) == []
    assert flagged(6, [1.5, -1.5, 1.5, 1.5, 1.5]) == [4]  # 4 of 5 on the upper side


def test_rule7_fifteen_within_one_sigma_either_side() -> None:
    inside = [0.5 * (-1) ** i for i in range(16)]
    assert flagged(7, inside) == [14, 15]
    edge = list(inside)
    edge[7] = 1.0  # on the 1 sigma line: not within (strict)
    assert flagged(7, edge) == []


def test_rule8_eight_beyond_one_sigma_either_side() -> None:
    outside = [1.5 * (-1) ** i for i in range(9)]
    assert flagged(8, outside) == [7, 8]
    edge = list(outside)
    edge[4] = -1.0
    assert flagged(8, edge) == []


def test_every_k_is_a_parameter() -> None:
    assert flagged(2, [0.5] * 5, k2=4) == [3, 4]
    assert flagged(3, [1, 2, 3, 4], k3=4) == [3]
    assert flagged(4, [0, 1, 0, 1, 0], k4=5) == [4]
    assert flagged(5, [2.5, 0, 0, 2.5, 0, 2.5], k5=3, m5=6) == [5]
    assert flagged(6, [1.5, 1.5], k6=2, m6=2) == [1]
    assert flagged(7, [0.1] * 3, k7=3) == [2]
    assert flagged(8, [2, -2, 2], k8=3) == [2]


def test_per_sample_centre_and_sigma_match_constant_ones() -> None:
    rng = np.random.default_rng(3)
    z = rng.normal(size=500).round(1)
    centre = np.sin(np.arange(500) / 20.0) * 4
    sigma = 0.5 + np.abs(np.cos(np.arange(500) / 30.0))
    rules = NelsonRules()
    moved = rules.flags(centre + z * sigma, centre, sigma)
    plain = rules.flags(z, 0.0, 1.0)
    for r in (1, 2, 5, 6, 7, 8):  # zone rules are invariant to per-sample centre and sigma
        np.testing.assert_array_equal(moved[r], plain[r], err_msg=f"rule {r}")


def test_flags_run_along_the_last_axis_of_2d_input() -> None:
    rng = np.random.default_rng(4)
    values = rng.integers(-4, 5, size=(3, 200)).astype(float)
    both = NelsonRules().flags(values, 0.0, 1.5)
    for row in range(3):
        one = NelsonRules().flags(values[row], 0.0, 1.5)
        for r in range(1, 9):
            np.testing.assert_array_equal(both[r][row], one[r])


# -------------------------------------------------------------------- equivalence
def _random_series(rng: np.random.Generator, n: int) -> np.ndarray:
    """Integer-valued pieces (ties, centre-line points), trends, zigzags and plateaus."""
    parts = []
    while sum(len(p) for p in parts) < n:
        kind = rng.integers(5)
        m = int(rng.integers(1, 30))
        if kind == 0:
            parts.append(rng.integers(-4, 5, m).astype(float))
        elif kind == 1:
            parts.append(np.cumsum(rng.choice([-1.0, 0.0, 1.0], m, p=[0.1, 0.1, 0.8])) - m / 2)
        elif kind == 2:
            parts.append(rng.choice([0.5, 1.5, 2.5]) * (-1.0) ** np.arange(m) + rng.integers(-1, 2))
        elif kind == 3:
            parts.append(np.full(m, float(rng.integers(-3, 4))))
        else:
            parts.append(rng.normal(0, 1.5, m))
    return np.concatenate(parts)[:n]


@pytest.mark.parametrize("seed", range(6))
def test_vectorised_flags_equal_the_loop_oracle(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = {} if seed % 2 == 0 else {"k2": 5, "k3": 4, "k4": 6, "k5": 3, "m5": 4, "k6": 2,
                                       "m6": 3, "k7": 7, "k8": 3}
    rules = NelsonRules(**params)
    for n in (1, 5, 20, 400):
        values = _random_series(rng, n)
        centre = rng.integers(-1, 2, n).astype(float) if seed % 3 else 0.0
        sigma = rng.choice([0.5, 1.0, 2.0], n) if seed % 3 else 1.0
        fast = rules.flags(values, centre, sigma)
        slow = loop_nelson(values, centre, sigma, **params)
        for r in range(1, 9):
            np.testing.assert_array_equal(fast[r], slow[r], err_msg=f"rule {r}, n={n}")


# ------------------------------------------------------------ counts and thresholds
def test_counts_and_default_thresholds() -> None:
    rules = create("rules", "nelson")
    assert rules.alarm_thresholds() == {1: 50, 5: 100, 6: 300, 8: 200}
    counts = rules.counts(rules.flags(np.array([[0.5] * 11, [5.0] * 11]), 0.0, 1.0))
    assert counts[2].tolist() == [3, 3] and counts[1].tolist() == [0, 11]


def test_thresholds_accept_rule_names_and_reject_unknown_rules() -> None:
    rules = NelsonRules(thresholds={"rule1": 10, 2: 5, "8": None})
    assert rules.alarm_thresholds() == {1: 10, 2: 5}
    with pytest.raises(ConfigError, match="unknown rule '9'"):
        NelsonRules(thresholds={9: 1})
    with pytest.raises(ConfigError, match="k5 <= m5"):
        NelsonRules(k5=4, m5=3)
    with pytest.raises(ConfigError, match="wrong type for 'k2'"):
        create("rules", "nelson", k2=2.5)


def test_bad_series_is_a_data_error() -> None:
    with pytest.raises(DataError, match="NaN/inf"):
        NelsonRules().flags(np.array([0.0, np.nan]), 0.0, 1.0)
    with pytest.raises(DataError, match="broadcast"):
        NelsonRules().flags(np.zeros(5), np.zeros(4), 1.0)


def test_western_electric_rules_map_onto_the_nelson_definitions() -> None:
    rng = np.random.default_rng(9)
    values = _random_series(rng, 600)
    we = WesternElectricRules().flags(values, 0.0, 1.0)
    nel = NelsonRules(k2=8).flags(values, 0.0, 1.0)
    for w, n in ((1, 1), (2, 5), (3, 6), (4, 2)):
        np.testing.assert_array_equal(we[w], nel[n])
    assert WesternElectricRules().alarm_thresholds() == {1: 50, 2: 100, 3: 300}


# ------------------------------------------------------------------------- constants
@pytest.mark.parametrize("n", range(2, 11))
def test_constants_match_the_standard_table(n: int) -> None:
    np.testing.assert_allclose(xbar_r_constants(n), STANDARD_TABLE[n], atol=1e-3)


def test_group_size_outside_2_to_10_is_a_config_error() -> None:
    for bad in (1, 11, 5.0):
        with pytest.raises(ConfigError, match="2..10"):
            xbar_r_constants(bad)
