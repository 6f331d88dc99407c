"""The Xbar chart's centre line following slow drift (`spc.center_ewma`, the DRV90L default)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from robodiag_spc.charts import XbarRChart
from robodiag_spc.detection import monitor
from robodiag_spc.settings import parse_settings

from robodiag.errors import ConfigError
from robodiag.registry import create_from_config

SAMPLES = 600


def _rules():
    return create_from_config("rules", {"name": "nelson"}, "rules")  # paper 001's thresholds


def _model(rng):
    """A fitted chart: 30 reference cycles of a repeatable fast wave (it fills the groups'
    ranges, as the motors' torque ripple does) plus a little noise."""
    wave = 0.5 * np.sin(2 * np.pi * np.arange(SAMPLES) / 3.0)
    ref = wave + 0.01 * rng.standard_normal((30, SAMPLES))
    return SimpleNamespace(chart=XbarRChart(n=5).fit(ref[:, :, None])), wave


def _alarmed(rules):
    def decide(flags):
        return any(int(flags[k].sum()) > t for k, t in rules.alarm_thresholds().items())
    return decide


def _cycles(rng, wave, offsets):
    return (wave + np.asarray(offsets)[:, None] + 0.01 * rng.standard_normal(
        (len(offsets), SAMPLES)))[:, :, None]


def test_a_slow_drift_alarms_a_fixed_centre_and_not_a_following_one() -> None:
    rng = np.random.default_rng(0)
    model, wave = _model(rng)
    sigma = float(model.chart.sigma_.mean())
    rules = _rules()
    drift = _cycles(rng, wave, np.linspace(0.0, 8 * sigma, 100))  # 8 sigma over 100 cycles
    fixed = monitor(model, drift, rules)
    following = monitor(model, drift, rules, 0.1, _alarmed(rules))
    fixed_alarms = sum(_alarmed(rules)({r: f[c : c + 1] for r, f in fixed.flags.items()})
                       for c in range(100))
    follow_alarms = sum(_alarmed(rules)({r: f[c : c + 1] for r, f in following.flags.items()})
                        for c in range(100))
    assert fixed_alarms > 50 and follow_alarms == 0
    # the points beyond the Xbar limits are judged against the same moving centre (rule 1)
    for mon in (fixed, following):
        np.testing.assert_array_equal(mon.xbar_beyond, mon.flags[1])
    assert fixed.xbar_beyond.sum() > following.xbar_beyond.sum()
    # each cycle's centre is the reference's moved by 0.1 towards every earlier (unalarmed) cycle
    center = model.chart.center_.T.copy()
    for c in range(3):
        np.testing.assert_allclose(following.center[c], center)
        center = 0.9 * center + 0.1 * following.xbar[c]


def test_a_step_fault_keeps_alarming_with_a_following_centre() -> None:
    rng = np.random.default_rng(1)
    model, wave = _model(rng)
    sigma = float(model.chart.sigma_.mean())
    rules = _rules()
    offsets = np.r_[np.zeros(10), np.full(20, 6 * sigma)]  # a fault from cycle 10 on
    mon = monitor(model, _cycles(rng, wave, offsets), rules, 0.1, _alarmed(rules))
    alarmed = [_alarmed(rules)({r: f[c : c + 1] for r, f in mon.flags.items()})
               for c in range(30)]
    assert alarmed == [False] * 10 + [True] * 20
    # alarmed cycles leave the centre where it was
    np.testing.assert_allclose(mon.center[29], mon.center[10])


@pytest.mark.parametrize("value", [0, 1.5, -0.1, True, "fast"])
def test_center_ewma_must_be_in_zero_one(value) -> None:
    message = r"spc.center_ewma: (must be a number in \(0, 1\]|expected float \| null)"
    with pytest.raises(ConfigError, match=message):
        parse_settings({"center_ewma": value})
