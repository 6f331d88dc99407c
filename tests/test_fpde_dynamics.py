"""Dynamic consistency residual: zero on the nominal closed loop, on the faulty joint only."""

from __future__ import annotations

import numpy as np
import pytest
from fpde_synth import beagle2_model, motion
from robodiag_fpde.dynamics import (
    control_residual,
    has_dynamics,
    plan_feedforward,
    residual_threshold,
)


@pytest.fixture(scope="module")
def beagle2():
    return beagle2_model()


def test_residual_names_the_joint_whose_own_dynamics_changed(beagle2):
    from robodiag.robot.control import closed_loop
    from robodiag.robot.motion import Trajectory

    t, q, qd = motion(samples=1500)
    traj = Trajectory(t=t, q=q, qd=qd, qdd=np.gradient(qd, t[1] - t[0], axis=0))
    heavy_j3 = beagle2.with_parameters(friction=np.array([1.0, 1.0, 30.0]))
    sim = closed_loop(beagle2, traj, variants=[beagle2, heavy_j3])
    dt = t[1] - t[0]
    tau_ff, kp, kd = plan_feedforward(beagle2, q, qd, dt)
    res = control_residual(beagle2, sim.q, sim.qd, q, qd, tau_ff, dt, gains=(kp, kd))
    assert np.allclose(res, control_residual(beagle2, sim.q, sim.qd, q, qd, tau_ff, dt))
    inner = slice(50, -50)
    healthy, faulty = np.abs(res[0, inner]).max(axis=0), np.abs(res[1, inner]).max(axis=0)
    # the nominal loop satisfies every row of the model up to discretisation
    assert healthy.max() < 0.05
    # more friction on joint 3: its row is violated, the coupled joints 1 and 2 stay consistent
    assert faulty[2] > 10 * healthy[2] and faulty[2] > 0.1
    assert faulty[0] < 0.05 and faulty[1] < 0.05
    thr = residual_threshold(res[:1], margin=2.0)
    assert thr.shape == (3,) and np.all(thr >= 2 * healthy)
    assert has_dynamics(beagle2) and not has_dynamics(object())
