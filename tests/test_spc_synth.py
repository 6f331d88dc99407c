"""Checks of the synthetic 6-axis Recordings of robodiag.testing (the SPC tests' data)."""

from __future__ import annotations

import numpy as np

from robodiag.testing import N_SAMPLES
from robodiag.testing import synthetic_recording as make_recording


def test_generator_shapes_and_fault_effect() -> None:
    normal = make_recording(3, seed=1)
    faulty = make_recording(3, "friction", seed=1)
    assert normal.data.shape == (3, N_SAMPLES, 31)
    assert normal.channel_names[-1] == "acc_z"
    # the friction fault changes only joint 5's torque and tracking error
    diff = np.abs(faulty.data - normal.data).max(axis=(0, 1))
    changed = {normal.channel_names[i] for i in np.flatnonzero(diff > 1e-9)}
    assert changed == {"q_fb_5", "qd_fb_5", "tau_fb_5"}
