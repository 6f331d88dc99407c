"""Seeded random fault scenarios for evaluation: reproducible, mixed as configured, with truth."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf
from robodiag_sim.scenarios import KINDS, draw_scenarios, scenario_settings, scenarios

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.paths import conf_dir
from robodiag.testing import config_file


def test_draws_are_reproducible_and_follow_the_mix():
    settings = scenario_settings({"count": 400, "seed": 3})
    first, again = draw_scenarios(settings, 3), draw_scenarios(settings, 3)
    assert first == again
    other = draw_scenarios(scenario_settings({"count": 400, "seed": 4}), 3)
    assert first != other
    kinds = [k for k, _ in first]
    assert set(kinds) == set(KINDS)  # equal weights by default
    only = scenario_settings({"count": 50, "mix": {"sensor": 1.0}})
    assert {k for k, _ in draw_scenarios(only, 3)} == {"sensor"}
    expected = {"healthy": 0, "joint": 1, "link": 1, "sensor": 1, "multiple": 2,
                "simultaneous": 2}
    for kind, faults in first:
        assert len(faults) == expected[kind]
        for f in faults:
            assert 1 <= f.get("joint", f.get("link", 1)) <= 3


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"count": 0}, "scenarios.count must be an integer >= 1"),
        ({"mix": {"bogus": 1}}, "unknown kind"),
        ({"mix": {"joint": 0}}, "positive sum"),
        ({"onset_min": 3, "onset_max": 1}, "min < max"),
        ({"cout": 3}, "unknown key"),
    ],
)
def test_bad_settings_are_one_line(settings, message):
    with pytest.raises(ConfigError, match=message):
        scenario_settings(settings)


def test_stage_simulates_each_scenario_with_its_truth(tmp_path):
    robot = OmegaConf.load(conf_dir() / "robot" / "beagle2.yaml").robot
    cfg = OmegaConf.create({
        "robot": robot,
        "task": OmegaConf.load(conf_dir() / "task" / "beagle2_deploy.yaml"),
        "sensors": OmegaConf.load(config_file("sensors", "beagle2")),
        "scenarios": {"count": 4, "seed": 3, "mix": {"healthy": 1, "link": 1}},
    })
    ctx = StageContext(stage="scenarios", plugin="sim.scenarios", run_dir=tmp_path, quiet=True)
    rec = scenarios.fn({}, cfg, ctx)["scenarios"]
    assert rec.n_cycles == 4 and rec.n_samples == 5000
    for c in range(4):
        faulty = rec.truth[c].any()
        assert faulty == (rec.labels["kind"][c] == "link")
        assert (rec.labels["fault"][c] == "none") == (not faulty)
    assert {str(f) for f in rec.labels["fault"]} == {"none", "link_deflection"}
    healthy = np.flatnonzero(rec.labels["kind"] == "healthy")
    assert healthy.size == 2  # seed 3 draws two of each kind; each scenario has its own seed
    assert not np.array_equal(rec.data[healthy[0]], rec.data[healthy[1]])
