"""SPC detection on the MuJoCo twin through the CLI path (slow: simulates 34 cycles per run)."""

from __future__ import annotations

import pytest

import robodiag


@pytest.mark.slow
def test_default_pipeline_alarms_on_joint5_friction_and_not_on_normal(tracking_args,
                                                                     run_dir_args) -> None:
    base = ["+robot=delta_drv90l", "+stage=detect", *tracking_args, *run_dir_args]
    faulty = robodiag.run(base)
    assert faulty["fault_detected"] is True and faulty["n_alarmed"] == faulty["n_cycles"]
    assert faulty["most_responsible_joint"] == 5
    assert all(t["channel"].endswith("_5") for t in faulty["top_channels"])
    normal = robodiag.run([*base, "fault=none", "force=true"])
    assert normal["fault_detected"] is False and normal["n_alarmed"] == 0
