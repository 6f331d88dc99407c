"""FPDE sensor plausibility: NaN, range, stuck, position/velocity consistency, blame."""

from __future__ import annotations

import numpy as np
import pytest
from fpde_synth import DT, motion
from robodiag_fpde.sensors import REASONS, reason_text

from robodiag.errors import ConfigError
from robodiag.registry import create


def joint_pair(seed=0):
    """One joint: (C=1, S, 2) measured position and velocity, their plan and scale."""
    t, q, qd = motion()
    rng = np.random.default_rng(seed)
    data = np.stack([q[:, 0] + rng.normal(0, 1e-4, len(t)), qd[:, 0] + rng.normal(0, 1e-3, len(t))],
                    axis=1)[None]
    desired = np.stack([q[:, 0], qd[:, 0]], axis=1)
    scale = np.full_like(desired, 0.02)
    return t, data, desired, scale


def run(data, desired, scale, **params):
    check = create("sensor_check", "plausibility", **params).fit(DT)
    return check.check(data, ["q_fb", "qd_fb"], desired, scale, [(0, 1)])


def bit(name):
    return 1 << REASONS.index(name)


def test_healthy_channels_are_plausible():
    _, data, desired, scale = joint_pair()
    flags, reasons = run(data, desired, scale)
    assert not flags.any() and not reasons.any()


def test_nan_and_out_of_range_are_flagged_from_their_first_sample():
    _, data, desired, scale = joint_pair()
    data[0, 1000, 1] = np.nan
    data[0, 3000, 0] = 9.0
    flags, reasons = run(data, desired, scale)
    assert reasons[0, 1] & bit("nan") and reasons[0, 0] & bit("range")
    assert not flags[0, :1000, 1].any() and flags[0, 1000:, 1].all()
    assert flags[0, 3000:, 0].all()
    flags, _ = run(data, desired, scale, latch=False)
    assert flags[0, 1000, 1] and not flags[0, 1001, 1]


def test_stuck_encoder_is_flagged_only_while_the_plan_moves():
    _, data, desired, scale = joint_pair()
    data[0, 2000:, 0] = data[0, 2000, 0]
    flags, reasons = run(data, desired, scale)
    assert reasons[0, 0] & bit("stuck") and not flags[0, :1900, 0].any()
    assert not reasons[0, 1] & bit("stuck")
    # a joint at rest at the end of the motion is not "stuck"
    _, data, desired, scale = joint_pair()
    data[0, 4950:, 0] = data[0, 4950, 0]
    assert not run(data, desired, scale)[0].any()


def test_position_bias_blames_the_position_and_velocity_bias_the_velocity():
    _, data, desired, scale = joint_pair()
    data[0, 1500:, 0] += 0.05  # encoder bias
    flags, reasons = run(data, desired, scale)
    assert reasons[0, 0] & bit("inconsistent") and not flags[0, :, 1].any()
    assert flags[0, 1500:, 0].all() and not flags[0, :1500, 0].any()
    assert reason_text(int(reasons[0, 0])) == "inconsistent"
    _, data, desired, scale = joint_pair()
    data[0, 1500:, 1] += 0.2  # tachometer bias
    flags, reasons = run(data, desired, scale)
    assert reasons[0, 1] & bit("inconsistent") and not flags[0, :, 0].any()


def test_bad_ranges_are_config_errors():
    with pytest.raises(ConfigError, match="sensor_check.ranges.q_fb"):
        create("sensor_check", "plausibility", ranges={"q_fb": [1.0, -1.0]}).fit(DT)
    with pytest.raises(ConfigError, match="sensor_check.stuck_window must be >= 2, got 1"):
        create("sensor_check", "plausibility", stuck_window=1).fit(DT)


@pytest.mark.parametrize("window", [2, 3, 4, 7, 100, 101, 900])
@pytest.mark.parametrize("layout", ["cycles, samples, channels", "channels first"])
def test_maybe_flat_is_the_window_definition(window: int, layout: str) -> None:
    """No step above the tolerance within the window shortened by one sample at each end,
    clipped to the motion, sample by sample."""
    from robodiag_fpde.sensors import _maybe_flat

    rng = np.random.default_rng(window)
    x = np.round(rng.normal(size=(2, 400, 3)), 1)  # quantised: flat runs of every length
    x[0, 100:260, 1] = 0.25
    if layout == "channels first":
        x = np.ascontiguousarray(np.moveaxis(x, 2, 0)).transpose(1, 2, 0)
    steps = np.abs(np.diff(x, axis=1)) > 1e-9  # step j between samples j and j + 1
    expected = np.zeros(x.shape, dtype=bool)
    for i in range(x.shape[1]):
        first = max(i - window // 2 + 1, 0)
        last = max(min(i + (window - 1) // 2 - 1, x.shape[1] - 1), first)
        expected[:, i] = ~steps[:, first:last].any(axis=1)
    assert np.array_equal(_maybe_flat(x, window, 1e-9), expected)
