"""FPDE engine on synthetic recordings: joint, link, sensor, multiple and modelling faults,
gripper windows and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from fpde_synth import DT, PlanarArm, motion, recording
from robodiag_fpde.engine import run_fpde
from robodiag_fpde.stages import bounds_bundle

from robodiag.errors import ConfigError, DataError
from robodiag.registry import create

ARM = PlanarArm()


@pytest.fixture(scope="module")
def bounds():
    t, q, qd = motion()
    gen = create("bounds", "kinematic", ee_floor=0.01, ee_velocity_floor=0.02,
                 joint_velocity_floor=0.02).fit(t, q, qd, ARM)
    return bounds_bundle(gen, DT, ARM.name)


def diagnose(rec, bounds, **kw):
    return run_fpde(rec, bounds, ARM, create("filter", "interval"),
                    create("reasoner", "component_based"), create("sensor_check", "plausibility"),
                    **kw)


def faulty(det, cycle=0):
    return [j + 1 for j, f in enumerate(det["faults"][cycle]) if f]


def components(det, cycle=0):
    return sorted({x for f in det["faults"][cycle] for x in f})


JOINT1 = {"kind": "joint", "joint": 1, "t": [2.0, 2.5], "size": 0.15}
LINK2 = {"kind": "link", "link": 2, "t0": 4.0, "scale": 1.15}


def test_healthy_run_has_no_faulty_interval(bounds):
    det = diagnose(recording([[], []]), bounds)
    assert not det["fault_detected"].any()
    assert det["faults"] == [[[] for _ in range(20)]] * 2


def test_joint_fault_is_isolated_in_its_intervals(bounds):
    det = diagnose(recording([[JOINT1]]), bounds)
    ints = faulty(det)
    assert ints and set(ints) <= {9, 10, 11}  # 2.0-2.5 s = intervals 9 and 10 (+ the edge)
    assert all("J1" in det["faults"][0][j - 1] for j in ints)
    assert {x for x in components(det) if not x.startswith("M")} == {"J1"}
    assert det["joint_explains"][0, ints[0] - 1].any()


def test_link_fault_is_translational_not_a_joint(bounds):
    det = diagnose(recording([[LINK2]]), bounds)
    assert faulty(det) == [17, 18, 19, 20]
    assert all(det["faults"][0][j] == ["L2"] for j in range(16, 20))
    est = det["link_estimate"][0, 17]
    assert est[1] == pytest.approx(0.35 * 1.15, rel=0.01)


def test_several_faults_at_once_and_in_different_intervals(bounds):
    both = [{"kind": "joint", "joint": 1, "t": [1.0, 1.5], "size": 0.12},
            {"kind": "joint", "joint": 3, "t": [1.0, 1.5], "size": 0.25}, LINK2]
    det = diagnose(recording([both]), bounds)
    first = {x for j in (5, 6) for x in det["faults"][0][j - 1] if not x.startswith("M")}
    assert first == {"J1", "J3"}
    assert det["faults"][0][18] == ["L2"]
    assert not any(det["faults"][0][j] for j in range(7, 16))


def test_sensor_fault_is_reported_as_such_and_reasoning_runs_on_repaired_data(bounds):
    bias = {"kind": "bias", "joint": 2, "t0": 1.5, "size": 0.05}
    det = diagnose(recording([[bias]]), bounds)
    assert faulty(det) == list(range(7, 21))
    assert all(det["faults"][0][j] == ["S:q_fb_2"] for j in range(6, 20))
    stuck = {"kind": "stuck", "joint": 3, "t0": 2.5}
    det = diagnose(recording([[stuck, LINK2]]), bounds)
    assert det["faults"][0][18] == ["L2", "S:q_fb_3"]  # repaired q3 keeps the link reasoning right


def test_nan_channel_is_a_sensor_fault_not_a_traceback(bounds):
    nan = {"kind": "nan", "joint": 1, "t0": 3.0}
    det = diagnose(recording([[nan]]), bounds)
    assert faulty(det) == list(range(13, 21))
    assert components(det) == ["S:q_fb_1"]


def test_modelling_error_when_no_component_explains_the_end_effector(bounds):
    rec = recording([[]])
    rec.data[0, 3000:3100, rec.index("ee_vy")] += 0.3  # the camera sees a speed no joint explains
    det = diagnose(rec, bounds)
    assert faulty(det) == [13]
    assert det["faults"][0][12] == ["Myv"]


def test_gripper_window_suppresses_behaviour_faults(bounds):
    rec = recording([[JOINT1]])
    det = diagnose(rec, bounds, gripper_windows=[[2.0, 2.75]])
    assert not det["fault_detected"].any()
    assert det["suppressed"][8:11].all() and det["suppressed"].sum() == 3
    assert any("gripper" in n for n in det["notes"])


def test_without_end_effector_channels_link_reasoning_is_skipped_with_a_note(bounds):
    det = diagnose(recording([[JOINT1, LINK2]], ee=False), bounds)
    assert any("link (translational) reasoning skipped" in n for n in det["notes"])
    assert "L2" not in components(det) and "J1" in components(det)
    with pytest.raises(DataError, match="ee_x, ee_y, ee_vx, ee_vy"):
        diagnose(recording([[]], ee=False), bounds, ee_source="measured")


def test_bad_input_is_a_clear_data_error(bounds):
    rec = recording([[]])
    with pytest.raises(DataError, match="lacks channel\\(s\\) q_fb_2"):
        names = [n for n in rec.channel_names if n != "q_fb_2"]
        diagnose(rec.select_channels(names), bounds)
    short = rec.select_channels(list(rec.channel_names))
    short.data = short.data[:, :4000]
    with pytest.raises(DataError, match="4000 samples per cycle but the planned motion"):
        diagnose(short, bounds)


def test_implausible_camera_samples_are_replaced_by_joint_kinematics(bounds):
    rec = recording([[JOINT1]])
    rec.data[0, 500:700, rec.index("ee_x")] = np.nan
    det = diagnose(rec, bounds)
    assert "S:ee_x" in det["faults"][0][2] and np.isfinite(det["values"]).all()
    assert {x for x in components(det) if not x.startswith(("M", "S"))} == {"J1"}


def reasoner_inputs(bounds, faults):
    """Filter result and judged values of one synthetic cycle, as the engine passes them."""
    rec = recording([faults])
    f = create("filter", "interval").fit(rec.n_samples)
    det = diagnose(rec, bounds)
    filtered = {k: det[k] for k in ("faulty", "ci", "cv", "deviation", "ratio")}
    half = 0.5 * (bounds["upper"] - bounds["lower"])
    return f, filtered, det["values"], half


def test_dynamic_isolation_names_the_inconsistent_joint_and_carries_over_one_interval(bounds):
    two = [{"kind": "joint", "joint": 1, "t": [2.0, 2.5], "size": 0.15},
           {"kind": "joint", "joint": 2, "t": [2.0, 2.5], "size": 0.15}]
    f, filtered, values, half = reasoner_inputs(bounds, two)
    reasoner = create("reasoner", "component_based").fit(ARM, ("x", "y"))
    ints = np.flatnonzero(filtered["faulty"][0, :, :4].any(axis=1))
    assert ints.tolist() == [8, 9]
    plain = reasoner.reason(filtered, f.index_, f.valid_, values, bounds["desired"], half)
    assert plain["joint"][0, 8].tolist() == [True, True, False]

    def named(z8, z9):
        z = np.zeros((1, 20, 3))
        z[0, 8], z[0, 9] = z8, z9
        out = reasoner.reason(filtered, f.index_, f.valid_, values, bounds["desired"], half,
                              consistency=z)
        return out["joint"][0, 8].tolist(), out["joint"][0, 9].tolist()

    # joint 2 only follows joint 1 (below root_ratio x the worst); in the next interval
    # nothing is inconsistent any more: joint 1 carries over
    assert named([50.0, 3.0, 0.0], [0.5, 0.2, 0.0]) == ([True, False, False],
                                                         [True, False, False])
    assert named([50.0, 30.0, 0.0], [0.0, 2.0, 0.0]) == ([True, True, False],
                                                          [False, True, False])


def test_dynamic_isolation_does_not_blame_an_in_bounds_joint_when_a_link_explains(bounds):
    f, filtered, values, half = reasoner_inputs(bounds, [LINK2])
    reasoner = create("reasoner", "component_based").fit(ARM, ("x", "y"))
    z = np.zeros((1, 20, 3))
    z[0, 16:, 1] = 5.0  # the longer link 2 also changes the dynamics of joint 2
    out = reasoner.reason(filtered, f.index_, f.valid_, values, bounds["desired"], half,
                          consistency=z)
    assert out["link"][0, 16:, 1].all() and not out["joint"][0, 16:].any()


def test_chunked_run_equals_one_block(bounds):
    from robodiag_fpde.engine import PER_CYCLE, run_fpde_chunked

    rec = recording([[], [JOINT1], [LINK2], [{"kind": "bias", "joint": 2, "t0": 1.5,
                                               "size": 0.05}], []])
    parts = [create("filter", "interval"), create("reasoner", "component_based"),
             create("sensor_check", "plausibility")]
    whole = run_fpde(rec, bounds, ARM, *parts)
    chunked = run_fpde_chunked(rec, bounds, ARM, *parts, chunk=2)
    for key in PER_CYCLE:
        if isinstance(whole[key], list):
            assert chunked[key] == whole[key]
        else:
            np.testing.assert_array_equal(chunked[key], whole[key])
    assert chunked["faults"][2][18] == ["L2"]


def test_power_up_encoder_bias_is_found_by_the_camera_not_blamed_on_the_joint(bounds):
    from robodiag_fpde.sensors import REASONS

    bias = {"kind": "bias", "joint": 2, "t0": 0.0, "size": 0.06}  # no jump to see: from t = 0
    det = diagnose(recording([[bias], [LINK2]]), bounds)
    named = components(det, 0)
    assert named == ["S:q_fb_2"] and len(faulty(det, 0)) >= 15
    assert det["sensor_reasons"][0, det["channels"].index("q_fb_2")] & (
        1 << REASONS.index("camera"))
    assert components(det, 1) == ["L2"]  # a link that changed length is not an encoder offset


def test_bounds_of_another_robot_are_rejected(bounds):
    other = dict(bounds, robot="delta_drv90l")
    with pytest.raises(DataError, match="built for robot 'delta_drv90l', the robot is 'planar3r'"):
        diagnose(recording([[]]), other)
    det = diagnose(recording([[LINK2]]), bounds, ee_source="model")
    assert det["notes"][0].startswith("fpde.ee_source=model") and "L2" not in components(det)


def test_reasoner_shares_out_of_unit_range_are_config_errors():
    with pytest.raises(ConfigError, match=r"fpde.reasoner.root_ratio must be in \[0, 1\], got 1.5"):
        create("reasoner", "component_based", root_ratio=1.5).fit(ARM, ("x", "y"))
    with pytest.raises(ConfigError, match="fpde.reasoner.link_tolerance must be in"):
        create("reasoner", "component_based", link_tolerance=-0.1).fit(ARM, ("x", "y"))
    assert create("reasoner", "component_based", joint_gain=1.0).fit(ARM, ("x",)).axes_ == ("x",)
