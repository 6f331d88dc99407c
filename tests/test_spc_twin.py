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
    assert faulty["top_channels"][0]["channel"].endswith("_5")
    normal = robodiag.run([*base, "fault=none", "force=true"])
    assert normal["fault_detected"] is False and normal["n_alarmed"] == 0


@pytest.mark.slow
def test_accelerometer_vibration_chart_sees_the_loose_belt(tracking_args, run_dir_args) -> None:
    """README figures: the default (the paper's chart, centre following drift) alarms on all 4
    seed-0 belt cycles, joint 5; so does the acc_z + vib_acc_z chart (spc=vibration, 40 samples),
    and on no normal one."""
    base = ["+robot=delta_drv90l", "+stage=detect", *tracking_args, *run_dir_args]
    default = robodiag.run([*base, "fault=belt_looseness_j5"])
    assert default["judge"] == "xbar_r" and default["n_alarmed"] == 4
    assert default["most_responsible_joint"] == 5
    acc = [*base, "preprocess=spc_acc_vibration", "spc=vibration", "force=true"]
    belt = robodiag.run([*acc, "fault=belt_looseness_j5"])
    normal = robodiag.run([*acc, "fault=none"])
    assert belt["n_alarmed"] == 4 and normal["n_alarmed"] == 0
    assert belt["t2_beyond_mean"] > 4 * normal["t2_beyond_mean"]
