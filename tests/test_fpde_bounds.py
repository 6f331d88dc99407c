"""FPDE bounds generators: kinematic (paper 000, Eq. 3) and dynamic (parameter-box envelope)."""

from __future__ import annotations

import numpy as np
import pytest
from fpde_synth import REPEATABILITY, PlanarArm, beagle2_model, motion
from robodiag_fpde.bounds_dynamic import parameter_box

from robodiag.errors import ConfigError, DataError
from robodiag.registry import create


def test_kinematic_bounds_follow_eq3_and_the_end_effector_rule():
    arm = PlanarArm()
    t, q, qd = motion()
    b = create("bounds", "kinematic", k=0.05, ee_floor=0.0, ee_velocity_floor=0.0,
               joint_velocity_floor=0.0).fit(t, q, qd, arm)  # the paper's Eq. 3, no floors
    assert b.variables_ == ["x", "y", "xv", "yv", "q1", "q2", "q3", "qd1", "qd2", "qd3"]
    td = arm.ee_position(q)[:, :2]
    half = 0.5 * (b.upper_ - b.lower_)
    assert np.allclose(b.desired_[:, :2], td)
    assert np.allclose(half[:, :2], 0.05 * np.abs(td))
    expected_joint = np.maximum(0.05 * np.abs(q), (10 / 9) * REPEATABILITY)
    assert np.allclose(half[:, 4:7], expected_joint)
    # both branches of the max occur on this motion
    assert (0.05 * np.abs(q) > (10 / 9) * REPEATABILITY).any()
    assert (0.05 * np.abs(q) < (10 / 9) * REPEATABILITY).any()
    assert np.allclose(half[:, 7:], 0.05 * np.abs(qd))
    assert np.allclose(half[:, 2:4], 0.05 * np.abs(arm.ee_velocity(q, qd)[:, :2]))


def test_kinematic_floors_widen_only_where_k_is_smaller():
    arm = PlanarArm()
    t, q, qd = motion()
    b = create("bounds", "kinematic", ee_floor=0.0, ee_velocity_floor=0.02,
               joint_velocity_floor=0.02)
    b.fit(t, q, qd, arm)
    half = 0.5 * (b.upper_ - b.lower_)
    assert half[0, 2:4].min() == pytest.approx(0.02)  # at rest: the floor
    assert np.allclose(half[:, 7:], np.maximum(0.05 * np.abs(qd), 0.02))


def test_kinematic_bounds_reject_bad_input():
    arm = PlanarArm()
    t, q, qd = motion()
    with pytest.raises(ConfigError, match="bounds.k must be >= 0"):
        create("bounds", "kinematic", k=-0.1).fit(t, q, qd, arm)
    with pytest.raises(DataError, match="2 joints, the robot model has 3"):
        create("bounds", "kinematic").fit(t, q[:, :2], qd[:, :2], arm)
    with pytest.raises(ConfigError, match="axes"):
        create("bounds", "kinematic").fit(t, q, qd, arm, axes=("x", "w"))
    q = q.copy()
    q[10, 1] = np.nan
    with pytest.raises(DataError, match="NaN"):
        create("bounds", "kinematic").fit(t, q, qd, arm)


def test_parameter_box_has_nominal_corners_and_seeded_samples():
    box = parameter_box(3, 0.05, 0.01, 0.5, samples=4, seed=1)
    assert len(box) == 1 + 8 + 4
    assert all(np.all(p == 1.0) for p in box[0])
    masses = np.array([p[0] for p in box])
    assert masses.min() == pytest.approx(0.95) and masses.max() == pytest.approx(1.05)
    again = parameter_box(3, 0.05, 0.01, 0.5, samples=4, seed=1)
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(box, again, strict=True))


@pytest.fixture(scope="module")
def beagle2():
    return beagle2_model()


def test_dynamic_bounds_envelope_contains_the_nominal_response_and_grows_with_tolerance(beagle2):
    t, q, qd = motion(samples=1500)
    narrow = create("bounds", "dynamic", mass_tolerance=0.01, friction_tolerance=0.1,
                    length_tolerance=0.001).fit(t, q, qd, beagle2)
    wide = create("bounds", "dynamic", mass_tolerance=0.2, friction_tolerance=2.0,
                  length_tolerance=0.02).fit(t, q, qd, beagle2)
    for b in (narrow, wide):
        assert np.all(b.lower_ <= b.desired_) and np.all(b.desired_ <= b.upper_)
        assert np.all(b.tau_lower_ <= b.tau_desired_ + 1e-12)
        assert np.all(b.tau_desired_ <= b.tau_upper_ + 1e-12)
    assert (wide.upper_ - wide.lower_).sum() > (narrow.upper_ - narrow.lower_).sum()
    # length tolerance 2 % of a 1 m arm: the end-effector envelope is more than 1 cm wide
    assert (wide.upper_[:, 0] - wide.lower_[:, 0]).max() > 0.01
    # the closed loop tracks the plan: its response stays close to the planned joints
    assert np.abs(narrow.desired_[:, 4:7] - q).max() < 0.02
    # the inverse-dynamics torque depends on the masses: the torque envelope is not degenerate
    assert (wide.tau_upper_ - wide.tau_lower_).min() > 0


def test_dynamic_bounds_reject_bad_tolerance(beagle2):
    t, q, qd = motion(samples=200)
    with pytest.raises(ConfigError, match="must be < 1"):
        create("bounds", "dynamic", mass_tolerance=1.5).fit(t, q, qd, beagle2)
    with pytest.raises(ConfigError, match="bounds.torque_floor must be >= 0, got -0.1"):
        create("bounds", "dynamic", torque_floor=-0.1).fit(t, q, qd, beagle2)
