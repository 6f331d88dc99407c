"""Each fault changes what the physics predicts (or, for sensor faults, only the sensor)."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf
from robodiag_sim.acquire import build_twin, cycle_rngs, simulate_recording
from robodiag_sim.faults import build_faults

from robodiag.errors import ConfigError
from robodiag.testing import config_file


def load(group: str, name: str):
    node = OmegaConf.load(config_file(group, name))
    return node.robot if group == "robot" else node


def faults_of(twin, items: list[dict]):
    return build_faults({"faults": items}, twin.robot)


@pytest.fixture(scope="module")
def delta():
    return build_twin(load("robot", "delta_drv90l"), load("task", "delta_pick_place"))


#: minutes of operation of the fixture cycles (acquire.start_min's default: a warm robot)
WARM = 60.0


@pytest.fixture(scope="module")
def delta_healthy(delta):
    return delta.run([], cycle_rngs(0, 0, 3)[0], start_min=WARM)


@pytest.fixture(scope="module")
def beagle():
    return build_twin(load("robot", "beagle2"), load("task", "beagle2_deploy"))


def rms(x: np.ndarray, axis: int = 1) -> np.ndarray:
    return np.sqrt((x**2).mean(axis=axis))


def test_healthy_cycles_track_within_the_controller_error(delta, delta_healthy) -> None:
    err = delta_healthy.q_motor - delta.traj.q[None]
    # a few tenths of a degree at most: friction against a PD servo, no integral action
    assert np.degrees(np.abs(err).max()) < 0.6
    assert np.degrees(rms(err).max()) < 0.15
    # back-to-back cycles of one warm robot differ only by the slow friction drift (the
    # physics has no per-cycle draw): a few 1e-4 of the torque, falling from cycle to cycle
    tau = np.abs(delta_healthy.tau).mean(axis=1)
    assert np.all(np.diff(tau[:, 0]) < 0)
    assert np.all(np.ptp(tau, axis=0) < 1e-3 * tau.mean(axis=0) + 1e-6)


def test_friction_j5_raises_joint5_torque_during_motion(delta, delta_healthy) -> None:
    faulty = delta.run(
        faults_of(delta, [{"name": "friction", "joint": 5, "severity": 2.0}]),
        cycle_rngs(0, 1, 3)[0],
        start_min=WARM,
    )
    moving = np.abs(delta.traj.qd[:, 4]) > 0.05
    normal = np.abs(delta_healthy.tau[:, moving, 4]).mean(axis=1)
    fault = np.abs(faulty.tau[:, moving, 4]).mean(axis=1)
    spread = normal.max() - normal.min()
    assert fault.min() - normal.max() > 10 * spread
    assert fault.mean() > 1.25 * normal.mean()
    # the other joints stay within their normal cycle-to-cycle range
    for j in (0, 1, 2, 3):
        a, b = np.abs(delta_healthy.tau[:, :, j]).mean(1), np.abs(faulty.tau[:, :, j]).mean(1)
        assert abs(a.mean() - b.mean()) < 3 * np.ptp(a) + 0.01 * a.mean()


def test_belt_looseness_moves_the_link_side_not_the_motor_side(delta, delta_healthy) -> None:
    """Default loose belt (5 % tension, +-2 mrad dead band), measured: link-side RMS error
    105 -> 190 mdeg, motor side 79 -> 61 mdeg (less bearing friction), mean |tau5| -0.3 %."""
    loose = faults_of(delta, list(load("fault", "belt_looseness_j5").faults))
    faulty = delta.run(loose, cycle_rngs(0, 1, 3)[0], start_min=WARM)
    q5 = delta.traj.q[None, :, 4]
    link_h, link_f = rms(delta_healthy.q_link[..., 4] - q5), rms(faulty.q_link[..., 4] - q5)
    motor_h, motor_f = rms(delta_healthy.q_motor[..., 4] - q5), rms(faulty.q_motor[..., 4] - q5)
    assert link_f.min() > 1.6 * link_h.max()  # lost motion in the dead band, softer belt
    # the motor encoder hardly sees it: its error even falls a little (the bearings' friction
    # falls with the tension), by far less than the link side rises
    assert 0.6 * motor_h.min() < motor_f.max() < motor_h.min()
    assert np.all(np.abs(motor_f - motor_h) < 0.3 * (link_f - link_h))
    tau_h, tau_f = np.abs(delta_healthy.tau[..., 4]).mean(), np.abs(faulty.tau[..., 4]).mean()
    assert abs(tau_f - tau_h) < 0.02 * tau_h


def test_belt_static_torque_two_spans(delta) -> None:
    """Below the slack torque both spans carry the load (stiffness k), above it only the
    tight one (k / 2); the slack torque scales with the tension."""
    from robodiag_sim.mjcf_twin import belt_torque

    joint = delta.robot.chain.joints[4]
    k, slack = joint.belt.stiffness, joint.belt.slack_torque
    assert (k, slack) == (900.0, 12.0)
    for tension in (1.0, 0.05):
        x_slack = slack * tension / k  # stretch at which the slack span unloads
        x = np.linspace(-0.99, 0.99, 21) * x_slack
        np.testing.assert_allclose(belt_torque(x, joint, tension, 0.0), k * x, atol=1e-12)
        beyond = x_slack * np.array([1.5, 3.0, 10.0])
        for sign in (1.0, -1.0):
            torque = belt_torque(sign * beyond, joint, tension, 0.0)
            np.testing.assert_allclose(
                torque, sign * (slack * tension + 0.5 * k * (beyond - x_slack)), rtol=1e-12)
    # a dead band shifts the taut span's engagement by the band
    band = 0.002
    x = np.array([0.01, 0.02])
    np.testing.assert_allclose(
        belt_torque(x, joint, 1.0, band) - belt_torque(x, joint, 1.0, 0.0), -0.5 * k * band)


@pytest.mark.parametrize(("tension", "backlash"), [(1.0, 0.0), (0.05, 0.002)])
def test_the_mujoco_belt_carries_what_belt_torque_says(delta, tension, backlash) -> None:
    """The model's belt (the taut span's tendon spring and the slackening span's actuator) puts
    on the rotor, at rest, the torque `belt_torque` gives for its stretch: healthy and loose."""
    import mujoco
    from robodiag_sim.faults import TwinParams
    from robodiag_sim.mjcf_twin import belt_torque

    params = TwinParams(6)
    params.belt_tension[4], params.backlash[4] = tension, backlash
    model = delta.model(delta.gains, delta.friction_factors(WARM), params)
    data = mujoco.MjData(model)
    ids = {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ("j5", "rotor5")}
    span = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "span5")
    scale, band = delta.belt_state(params)
    joint = delta.robot.chain.joints[4]
    for stretch in (-0.01, -0.0025, -0.001, 0.0005, 0.0015, 0.003, 0.01):
        mujoco.mj_resetData(model, data)
        data.qpos[model.jnt_qposadr[ids["rotor5"]]] = stretch  # the link at 0
        mujoco.mj_forward(model, data)
        on_rotor = data.qfrc_passive[model.jnt_dofadr[ids["rotor5"]]] + data.actuator_force[span]
        assert -on_rotor == pytest.approx(
            float(belt_torque(stretch, joint, scale[4], band[4])), rel=1e-9, abs=1e-12)


def test_inside_the_dead_band_only_the_residual_tension_carries(delta) -> None:
    """In the loose belt's dead band the teeth are not engaged (the taut span carries nothing);
    the residual pretension still transmits up to half the lowered slack torque (the slackening
    span, belt friction on the pulleys): the sim README's "Loose belt"."""
    from robodiag_sim.mjcf_twin import belt_torque

    joint = delta.robot.chain.joints[4]
    k, limit = joint.belt.stiffness, 0.5 * joint.belt.slack_torque * 0.05
    inside = np.linspace(-0.0019, 0.0019, 9)
    np.testing.assert_allclose(belt_torque(inside, joint, 0.05, 0.002),
                               np.clip(0.5 * k * inside, -limit, limit), atol=1e-12)
    assert np.abs(belt_torque(inside, joint, 0.05, 0.002)).max() == pytest.approx(limit)


def test_loose_belt_lowers_the_bearing_friction(delta) -> None:
    """The joint-5 Coulomb friction of the twin's model is the joint's own plus the pulley
    bearings' at the belt's tension (unit draw x fault), times the unit's friction factor."""
    from robodiag_sim.faults import TwinParams

    joint = delta.robot.chain.joints[4]
    fric = delta.friction_factors(WARM)

    def coulomb(params: TwinParams) -> float:
        model = delta.model(delta.gains, fric, params)
        import mujoco

        aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "friction5")
        return float(model.actuator_forcerange[aid, 1])

    healthy, loose = TwinParams(6), TwinParams(6)
    faults_of(delta, list(load("fault", "belt_looseness_j5").faults))[0].apply(loose)
    assert loose.belt_tension[4] == pytest.approx(1 / 20) and loose.backlash[4] == 0.002
    for params in (healthy, loose):
        tension = delta.unit.belt_tension[4] * params.belt_tension[4]
        expected = (joint.coulomb + joint.belt.bearing_friction * tension) * fric[4]
        assert coulomb(params) == pytest.approx(expected, rel=1e-12)
    assert coulomb(healthy) - coulomb(loose) > 0.08 * fric[4]


def test_encoder_bias_shifts_only_the_measured_angle(delta) -> None:
    sensors = load("sensors", "delta_drv90l")
    bias = faults_of(delta, [{"name": "encoder_bias", "joint": 1, "severity": 0.5}])
    healthy = simulate_recording(delta, sensors, [], 1, seed=7, stream=1)
    faulty = simulate_recording(delta, sensors, bias, 1, seed=7, stream=1)
    diff = faulty.data - healthy.data
    changed = [c for k, c in enumerate(faulty.channel_names) if np.abs(diff[..., k]).max() > 0]
    assert changed == ["q_fb_1"]
    np.testing.assert_allclose(
        np.degrees(faulty.channel("q_fb_1") - healthy.channel("q_fb_1")), 0.5, atol=1e-3
    )
    assert faulty.truth_components == ("S:q_fb_1",) and faulty.truth.all()


def test_other_encoder_faults(delta) -> None:
    sensors = load("sensors", "delta_drv90l")
    items = [
        {"name": "encoder_stuck", "joint": 2, "onset": 5.0, "duration": 2.0},
        {"name": "encoder_drift", "joint": 3, "severity": 0.1, "onset": 1.0},
        {"name": "encoder_noise", "joint": 4, "severity": 0.2},
    ]
    rec = simulate_recording(delta, sensors, faults_of(delta, items), 1, seed=3, stream=1)
    ref = simulate_recording(delta, sensors, [], 1, seed=3, stream=1)
    t = rec.time
    stuck = rec.channel("q_fb_2")[0, (t >= 5.0) & (t < 7.0)]
    assert np.all(stuck == stuck[0]) and np.ptp(ref.channel("q_fb_2")[0, (t >= 5) & (t < 7)]) > 0
    drift = np.degrees(rec.channel("q_fb_3") - ref.channel("q_fb_3"))[0]
    np.testing.assert_allclose(drift[t >= 1.0], 0.1 * (t[t >= 1.0] - 1.0), atol=1e-3)
    assert np.all(drift[t < 1.0] == 0)
    noise = np.degrees(rec.channel("q_fb_4") - ref.channel("q_fb_4"))[0]
    assert noise.std() == pytest.approx(0.2, rel=0.1)
    assert rec.truth_components == ("S:q_fb_2", "S:q_fb_3", "S:q_fb_4")


def test_payload_raises_shoulder_torque(delta, delta_healthy) -> None:
    heavy = delta.run(
        faults_of(delta, [{"name": "payload", "severity": 2.0, "onset": 7.0}]),
        cycle_rngs(0, 1, 1)[0],
        start_min=WARM,  # the healthy cycles' minute, so the gearbox drift is the same
    )
    t = delta.traj.t
    before, after = t < 7.0, t >= 7.0
    normal = np.abs(delta_healthy.tau[0, :, 1])
    loaded = np.abs(heavy.tau[0, :, 1])
    assert abs(loaded[before].mean() - normal[before].mean()) < 0.01 * normal[before].mean()
    assert loaded[after].mean() > 1.1 * normal[after].mean()


def test_case_study_faults_act_in_their_intervals(beagle) -> None:
    faults = build_faults(load("fault", "beagle2_case_study"), beagle.robot)
    sensors = load("sensors", "beagle2")
    rec = simulate_recording(beagle, sensors, faults, 1, seed=0, stream=1)
    ref = simulate_recording(beagle, sensors, [], 1, seed=0, stream=1)
    t = rec.time
    assert rec.truth_components == ("C", "J1", "J3", "L2")
    truth = dict(zip(rec.truth_components, rec.truth[0].T, strict=True))
    np.testing.assert_array_equal(truth["L2"], (t >= 1.5) & (t < 1.75))
    np.testing.assert_array_equal(truth["J1"], (t >= 2.75) & (t < 3.0))

    def dev(name: str, lo: float, hi: float) -> float:
        m = (t >= lo) & (t < hi)
        return float(np.abs(rec.channel(name)[0, m] - ref.channel(name)[0, m]).max())

    # link-2 deflection: the end-effector moves off, the joint encoders do not
    assert dev("ee_y", 1.5, 1.75) > 0.03
    assert max(dev(f"q_fb_{j}", 1.5, 1.75) for j in (1, 2, 3)) < np.radians(0.1)
    # joint-1 servo fault: joint 1 and the end-effector are off by degrees / centimetres
    assert dev("q_fb_1", 2.8, 3.0) > np.radians(5.0)
    assert dev("ee_y", 2.8, 3.0) > 0.05
    # joint-3 friction: joint 3 lags by degrees while the fault lasts
    assert dev("q_fb_3", 3.75, 4.25) > np.radians(1.5)
    # collision on joint 2: a torque and angle disturbance at 0.30-0.36 s only
    assert dev("q_fb_2", 0.3, 0.45) > np.radians(0.5)
    # outside the faulty intervals the cycle is healthy
    assert dev("ee_x", 0.6, 1.5) < 0.01 and dev("q_fb_1", 0.6, 1.5) < np.radians(0.1)


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ({"name": "friction", "joint": 7}, "joint 7 does not exist on robot 'delta_drv90l'"),
        ({"name": "friction", "joint": 5, "severity": -1.0}, "must be >= 0"),
        ({"name": "belt_looseness", "joint": 2}, "joint 2 of robot 'delta_drv90l' has no belt"),
        ({"name": "link_deflection", "link": 0}, "link 0 does not exist"),
        ({"name": "friction", "joint": 5, "onset": -1.0}, "onset"),
        ({"name": "collision", "joint": 1, "duration": None}, "finite duration"),
        ({"name": "frication", "joint": 5}, "unknown fault 'frication'"),
        ({"name": "friction", "joint": 5, "sevrity": 1.0}, "unknown parameter 'sevrity'"),
        ({"name": "friction", "joint": "5"}, "wrong type for 'joint'"),
    ],
)
def test_bad_fault_config_is_one_clear_error(delta, item: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        faults_of(delta, [item])
    assert "\n" not in str(info.value)


def test_torque_ripple_is_part_of_the_motor_torque(delta) -> None:
    from robodiag_sim.twin import Twin

    rippled = Twin(
        delta.robot,
        load("task", "delta_pick_place"),
        delta.gains,
        delta.timestep,
        delta.variation,
        torque_noise=[0, 0, 0, 0, 0.05, 0],
    )
    rngs = cycle_rngs(0, 0, 1)[0]
    a = delta.run([], cycle_rngs(0, 0, 1)[0], start_min=WARM)
    b = rippled.run([], rngs, start_min=WARM)
    diff = (b.tau - a.tau)[0]
    assert 0.02 < diff[:, 4].std() < 0.08  # white ripple, sampled at 6 ms
    assert np.abs(diff[:, :4]).max() < 0.05 * np.abs(a.tau[0, :, :4]).max()
    with pytest.raises(ConfigError, match="torque_noise"):
        Twin(
            delta.robot,
            load("task", "delta_pick_place"),
            delta.gains,
            delta.timestep,
            delta.variation,
            torque_noise=-1.0,
        )


def test_accelerometer_matches_mujocos_own_sensor(delta) -> None:
    """The sensor model differentiates the tool velocity instead of MuJoCo's accelerometer
    (which costs ~40 % of the step); both read the same proper acceleration."""
    import mujoco
    from mujoco import rollout
    from robodiag_sim.faults import TwinParams
    from robodiag_sim.twin import _rotate_inverse

    variant, gains, fric = delta.variant, delta.gains, delta.friction_factors(WARM)
    model = delta.model(gains, fric, TwinParams(6))
    from robodiag_sim.mjcf_twin import TwinOptions, twin_mjcf

    tension, band = delta.belt_state(TwinParams(6))
    xml = twin_mjcf(variant, TwinOptions(timestep=delta.timestep, kp=list(gains.kp),
                                         kd=list(gains.kd), coulomb_slope=delta.coulomb_slope,
                                         belt_tension=list(tension), backlash=list(band),
                                         friction_scale=[(f, f) for f in fric]))
    xml = xml.replace("<sensor>", '<sensor>\n    <accelerometer name="acc_ref" site="tool"/>')
    ref_model = mujoco.MjModel.from_xml_string(xml)
    assert ref_model.nsensordata == model.nsensordata + 3
    data = mujoco.MjData(ref_model)
    state = delta.initial_state(ref_model, data, TwinParams(6))
    steps = 6000
    ctrl = delta.controls([], gains)[:steps][None]  # one column per actuator, spans included
    _, sens = rollout.rollout(ref_model, data, state[None], ctrl)
    sens = sens[0]
    acc_ref = sens[:, :3]
    vel = sens[:, 3 + 5 * 6 + 3 : 3 + 5 * 6 + 6]
    quat = sens[:, 3 + 5 * 6 + 6 :]
    acc = _rotate_inverse(quat[:-1], (vel[1:] - vel[:-1]) / delta.timestep - delta.robot.gravity)
    err = np.abs(acc - acc_ref[:-1])
    assert err.max() < 0.01 * np.abs(acc_ref).max()
    assert np.abs(acc_ref[:, 2]).mean() > 5.0  # gravity along the tool z axis, plus motion


def test_motor_current_channel_is_torque_over_gear_and_kt(delta) -> None:
    sensors = {
        "channels": [
            {"kind": "tau_fb", "joints": [2, 5]},
            {"kind": "current", "joints": [2, 5], "torque_constant": 0.4},
        ]
    }
    rec = simulate_recording(delta, sensors, [], 1, seed=0, stream=0)
    for j, gear in ((2, 100.0), (5, 50.0)):
        np.testing.assert_allclose(
            rec.channel(f"current_{j}"), rec.channel(f"tau_fb_{j}") / (gear * 0.4), rtol=1e-12
        )
    assert rec.channels[2].unit == "A"
    with pytest.raises(ConfigError, match="torque_constant"):
        simulate_recording(delta, {"channels": [{"kind": "current"}]}, [], 1, seed=0, stream=0)
