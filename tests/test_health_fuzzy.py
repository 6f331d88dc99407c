"""The fuzzy robot health index: paper 001 Table 8 / Fig. 14, skfuzzy equivalence, bad config."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import robodiag_health.plugin  # noqa: F401
from omegaconf import OmegaConf

from robodiag.errors import ConfigError, DataError
from robodiag.registry import create, create_from_config
from robodiag.testing import config_file

TABLE_8 = [  # (RAEI, RTI) -> RHI of paper 001 Table 8
    (0.9082, 0.9187, 0.92),
    (0.5197, 0.0489, 0.194),
    (0.1799, 1.7e-57, 0.08),
]


def default_params() -> dict:
    params = OmegaConf.to_container(OmegaConf.load(config_file("fuzzy", "rhi_mamdani")))
    params.pop("name")
    return params


@pytest.fixture(scope="module")
def rhi():
    cfg = OmegaConf.load(config_file("fuzzy", "rhi_mamdani"))
    return create_from_config("fuzzy", cfg, "fuzzy").fit()


def build(params: dict):
    return create("fuzzy", "rhi_mamdani", **params).fit()


def test_default_rule_base_reproduces_table_8(rhi):
    raei, rti, expected = np.array(TABLE_8).T
    np.testing.assert_allclose(rhi.evaluate(raei, rti), expected, atol=0.02)
    for a, t, e in TABLE_8:  # scalars give floats
        value = rhi.evaluate(a, t)
        assert isinstance(value, float) and abs(value - e) <= 0.02


def test_surface_extremes_are_those_of_fig_14(rhi):
    grid = np.linspace(0.0, 1.0, 201)
    surface = rhi.evaluate(*np.meshgrid(grid, grid))
    assert surface.shape == (201, 201)
    assert abs(surface.max() - 0.92) <= 0.01 and abs(surface.min() - 0.08) <= 0.01
    # the healthiest corner is the maximum, the worst corner the minimum
    assert rhi.evaluate(1.0, 1.0) == pytest.approx(surface.max())
    assert rhi.evaluate(0.0, 0.0) == pytest.approx(surface.min())


def test_rhi_grows_with_each_index(rhi):
    # a centroid Mamdani surface is not strictly monotone (a weakly fired set pulls the centroid
    # a little), but it never drops by more than a few thousandths as an index improves
    grid = np.linspace(0.0, 1.0, 101)
    surface = rhi.evaluate(*np.meshgrid(grid, grid))  # rows: rti, columns: raei
    assert np.diff(surface, axis=0).min() > -0.005 and np.diff(surface, axis=1).min() > -0.005
    assert (surface[-1] - surface[0]).min() > 0.2 and (surface[:, -1] - surface[:, 0]).min() > 0.2


def test_rti_tolerates_larger_deviation_than_raei(rhi):
    # the same drop from full health costs less in RTI than in RAEI
    assert rhi.evaluate(1.0, 0.6) > rhi.evaluate(0.6, 1.0)
    assert rhi.memberships("rti", np.array([0.6]))[0, -1] > rhi.memberships("raei",
                                                                           np.array([0.6]))[0, -1]


def test_rules_are_data(rhi):
    params = default_params()
    for rule in params["rules"]:
        if rule["raei"] == "high" and rule["rti"] == "high":
            rule["rhi"] = "severe_aging"
    changed = build(params)
    assert changed.evaluate(1.0, 1.0) == pytest.approx(1 / 12, abs=1e-3)
    assert changed.evaluate(0.0, 0.0) == pytest.approx(rhi.evaluate(0.0, 0.0))


def test_broadcasting_and_shapes(rhi):
    out = rhi.evaluate(np.full((2, 3), 0.9), 0.95)
    assert out.shape == (2, 3)
    np.testing.assert_allclose(out, rhi.evaluate(0.9, 0.95))
    raei, rti = np.linspace(0, 1, 5000), np.linspace(1, 0, 5000)
    many = rhi.evaluate(raei, rti)  # spans blocks
    assert many.shape == (5000,)
    picks = np.r_[0, 255, 256, 257, 511, 512, 2500, 4863, 4864, 4999]  # around block edges
    np.testing.assert_allclose(many[picks], [rhi.evaluate(raei[k], rti[k]) for k in picks])


def test_vectorised_equals_skfuzzy_on_random_points(rhi):
    rng = np.random.default_rng(7)
    raei, rti = rng.random(150), rng.random(150)
    raei = np.concatenate([raei, [0.0, 1.0, 0.0, 1.0, 0.55, 0.3], np.array(TABLE_8)[:, 0]])
    rti = np.concatenate([rti, [0.0, 1.0, 1.0, 0.0, 0.25, 0.5], np.array(TABLE_8)[:, 1]])
    np.testing.assert_allclose(rhi.evaluate(raei, rti), rhi.reference_evaluate(raei, rti),
                               atol=1e-3)


@pytest.mark.slow
def test_vectorised_equals_skfuzzy_on_10000_random_points(rhi):
    rng = np.random.default_rng(2026)
    raei, rti = rng.random(10_000), rng.random(10_000)
    fast, ref = rhi.evaluate(raei, rti), rhi.reference_evaluate(raei, rti)
    assert np.abs(fast - ref).max() <= 1e-3


# ------------------------------------------------------------------------------- bad input
def test_uncovered_universe_is_a_config_error():
    params = default_params()
    params["inputs"]["raei"]["sets"]["low"]["points"] = [0.0, 0.0, 0.3, 0.4]
    params["inputs"]["raei"]["sets"]["medium"]["points"] = [0.45, 0.55, 0.8]
    with pytest.raises(ConfigError, match=r"fuzzy\.inputs\.raei\.sets.*uncovered") as err:
        build(params)
    assert "\n" not in str(err.value) and "leave [0.4, 0.45] of the universe" in str(err.value)


def test_uncovered_output_universe_is_a_config_error():
    params = default_params()
    params["output"]["sets"]["good"]["points"] = [0.95, 1.0, 1.25]
    with pytest.raises(ConfigError, match=r"fuzzy\.output\.sets.*uncovered"):
        build(params)


def test_rule_naming_an_unknown_set_is_a_config_error():
    params = default_params()
    params["rules"][4]["rti"] = "moderate"
    with pytest.raises(ConfigError, match=r"rules\[4\]: unknown rti set 'moderate'; rti has: "
                                          r"low, medium, high"):
        build(params)
    params = default_params()
    params["rules"][0]["rhi"] = "dead"
    with pytest.raises(ConfigError, match=r"unknown rhi set 'dead'"):
        build(params)


def test_rule_base_with_a_gap_is_a_config_error():
    params = default_params()
    params["rules"] = [r for r in params["rules"] if not (r["raei"] == r["rti"] == "low")]
    with pytest.raises(ConfigError, match=r"no rule fires at raei=0, rti=0"):
        build(params)


@pytest.mark.parametrize(
    "path, value, message",
    [
        (("inputs", "raei", "sets", "low", "shape"), "bell", r"unknown shape 'bell'"),
        (("inputs", "rti", "sets", "low", "points"), [0.0, 0.25], r"triangle needs 3 finite"),
        (("inputs", "rti", "sets", "medium", "points"), [0.3, 0.2, 0.5], r"non-decreasing"),
        (("inputs", "rti", "universe"), [1.0, 0.0], r"universe: need finite low < high"),
        (("rules",), [], r"non-empty list"),
        (("resolution",), 3, r"resolution must be an integer >= 11"),
    ],
)
def test_malformed_config_is_a_config_error(path, value, message):
    params = copy.deepcopy(default_params())
    node = params
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ConfigError, match=message):
        build(params)


def test_wrong_parameter_name_is_a_config_error():
    with pytest.raises(ConfigError, match=r"unknown parameter 'rulez'"):
        create("fuzzy", "rhi_mamdani", rulez=[], **default_params())


@pytest.mark.parametrize("raei, rti, bad", [(1.2, 0.5, "raei = 1.2"), (0.5, -0.01, "rti = -0.01"),
                                            (np.nan, 0.5, "raei = nan")])
def test_inputs_outside_unit_interval_are_a_data_error(rhi, raei, rti, bad):
    with pytest.raises(DataError, match=rf"{bad}.*outside its universe \[0, 1\]") as err:
        rhi.evaluate(np.array([0.5, raei]), np.array([0.5, rti]))
    assert "\n" not in str(err.value)
    with pytest.raises(DataError):
        rhi.reference_evaluate(raei, rti)


def test_validate_config_checks_before_a_run():
    params = default_params()
    params["rules"][2]["raei"] = "huge"
    system = create("fuzzy", "rhi_mamdani", **params)  # the constructor only stores parameters
    with pytest.raises(ConfigError, match=r"rules\[2\]: unknown raei set 'huge'"):
        system.validate_config()
    create("fuzzy", "rhi_mamdani", **default_params()).validate_config()
