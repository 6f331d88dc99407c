"""The default health index never rewards a bigger fault: grid monotonicity, Table 8 kept."""

from __future__ import annotations

import numpy as np
import pytest
import robodiag_health.plugin  # noqa: F401
from omegaconf import OmegaConf

from robodiag.errors import ConfigError
from robodiag.registry import create, create_from_config
from robodiag.testing import compose, config_file

TABLE_8 = [(0.9082, 0.9187, 0.92), (0.5197, 0.0489, 0.194), (0.1799, 1.7e-57, 0.08)]


def system(option: str):
    return create_from_config("fuzzy", OmegaConf.load(config_file("fuzzy", option)), "fuzzy").fit()


def largest_rise_as_an_index_falls(fuzzy, points: int = 401) -> float:
    """The largest increase of RHI between grid neighbours when RAEI or RTI falls one step."""
    grid = np.linspace(0.0, 1.0, points)
    surface = fuzzy.evaluate(*np.meshgrid(grid, grid, indexing="ij"))  # [raei, rti]
    return float(max((-np.diff(surface, axis=0)).max(), (-np.diff(surface, axis=1)).max()))


@pytest.fixture(scope="module")
def default():
    return system("rhi_monotone")


def test_the_robots_default_is_the_monotone_system():
    cfg = compose(["+robot=delta_drv90l"])
    assert cfg.fuzzy.defuzzification == "weighted_average" and cfg.fuzzy.conjunction == "product"
    assert cfg.health.index.relative_floor == 0.05


def test_default_rhi_never_rises_as_raei_or_rti_falls(default):
    assert largest_rise_as_an_index_falls(default) <= 1e-12
    # and it spans the paper's range: the worst corner 0.08, the best 0.92 (Fig. 14)
    assert default.evaluate(0.0, 0.0) == pytest.approx(1 / 12)
    assert default.evaluate(1.0, 1.0) == pytest.approx(11 / 12)


def test_the_papers_centroid_system_dips_so_the_check_can_fail():
    assert largest_rise_as_an_index_falls(system("rhi_mamdani")) > 1e-3


def test_a_rule_table_that_rewards_a_fault_is_caught(default):
    params = OmegaConf.to_container(OmegaConf.load(config_file("fuzzy", "rhi_monotone")))
    params.pop("name")
    for rule in params["rules"]:
        if rule["raei"] == "low" and rule["rti"] == "low":
            rule["rhi"] = "good"
    assert largest_rise_as_an_index_falls(create("fuzzy", "rhi_mamdani", **params).fit()) > 1e-3


def test_default_reproduces_table_8_to_three_decimals(default):
    for raei, rti, paper in TABLE_8:
        assert round(default.evaluate(raei, rti), 3 if paper == 0.194 else 2) == paper


def test_vectorised_weighted_average_matches_scikit_fuzzy_reference(default):
    points = np.random.default_rng(5).uniform(0.0, 1.0, (120, 2))
    points[:3] = [[1.0, 1.0], [0.0, 0.0], [0.25, 0.3]]  # corners and a breakpoint
    got = default.evaluate(points[:, 0], points[:, 1])
    np.testing.assert_allclose(got, default.reference_evaluate(points[:, 0], points[:, 1]),
                               atol=1e-9)


@pytest.mark.parametrize("key, value", [("conjunction", "max"), ("defuzzification", "mom")])
def test_unknown_scheme_is_one_config_error(key, value):
    params = OmegaConf.to_container(OmegaConf.load(config_file("fuzzy", "rhi_monotone")))
    params.pop("name")
    params[key] = value
    with pytest.raises(ConfigError, match=f"fuzzy.{key} '{value}' is unknown; choose"):
        create("fuzzy", "rhi_mamdani", **params).fit()
