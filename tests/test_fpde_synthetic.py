"""Checks of the synthetic FPDE data of tests/fpde_synth.py."""

from __future__ import annotations

import numpy as np
from fpde_synth import DT, SAMPLES, PlanarArm, motion, recording, simulate


def test_planar_arm_reach_and_velocity_match_finite_differences():
    arm = PlanarArm()
    assert np.allclose(arm.ee_position(np.zeros(3))[:2], [1.0, 0.0])
    t, q, qd = motion()
    pos = arm.ee_position(q)
    vel = arm.ee_velocity(q, qd)
    assert np.allclose(np.gradient(pos[:, 0], DT)[5:-5], vel[5:-5, 0], atol=1e-4)


def test_simulate_healthy_tracks_the_command_and_faults_have_truth():
    data, comps, truth = simulate()
    assert comps == [] and truth.shape == (SAMPLES, 0)
    assert np.abs(data[:, 6:9] - data[:, 0:3]).max() < 0.02
    rec = recording([[], [{"kind": "joint", "joint": 1, "t": [2.0, 3.0], "size": 0.1}]])
    rec.validate()
    assert rec.truth_components == ("J1",) and not rec.truth[0].any() and rec.truth[1].any()
