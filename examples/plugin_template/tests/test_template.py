"""The template plugin's own tests: its components keep their kinds' contracts, its stage runs
as the runner would run it (robodiag.testing), on small synthetic recordings."""

from __future__ import annotations

import numpy as np
import pytest

from robodiag import registry
from robodiag.errors import ConfigError
from robodiag.testing import compose, run_stage, synthetic_recording


def test_components_fulfil_their_kinds():
    for kind_name, name in (("smoother", "moving_average"), ("rules", "streak")):
        registry.check_component(kind_name, registry.get(kind_name, name).obj)


def test_moving_average_and_streak():
    smooth = registry.create("smoother", "moving_average", window=3)
    np.testing.assert_allclose(smooth.smooth([0, 3, 0, 3, 0]), [1, 1, 2, 1, 1])
    rules = registry.create("rules", "streak", k=3)
    flags = rules.flags(np.array([1, 1, 1, 1, -1, 0, 1]), 0.0, 1.0)[1]
    assert flags.tolist() == [False, False, True, True, False, False, False]


def test_drift_stage_flags_the_faulty_joint():
    cfg = compose(["drift.threshold=4"])
    ref = synthetic_recording(8, seed=1)
    healthy = run_stage("template.drift", {"reference": ref,
                                           "recordings": synthetic_recording(6, seed=2)}, cfg)
    assert healthy["summary"]["fault_detected"] is False
    faulty = run_stage("template.drift", {"reference": ref, "recordings": synthetic_recording(
        6, fault="friction", severity=2.0, seed=3)}, cfg)
    assert faulty["summary"]["fault_detected"] is True
    assert faulty["summary"]["worst_joint"] == 5 and 5 in faulty["summary"]["drifted_joints"]


def test_bad_threshold_is_a_config_error():
    with pytest.raises(ConfigError, match="drift.threshold must be > 0"):
        run_stage("template.drift", {"reference": synthetic_recording(2),
                                     "recordings": synthetic_recording(2)},
                  compose(["drift.threshold=0"]))
