"""The twin's variation model: one manufacturing draw per robot, slow friction drift, sensor
noise per cycle; and the motor encoder's counts_per_rev."""

from __future__ import annotations

import math

import numpy as np
import pytest
from omegaconf import OmegaConf
from robodiag_sim.acquire import build_twin, cycle_rngs, simulate_recording
from robodiag_sim.sensors import channel_plan
from robodiag_sim.variation import Variation, draw_unit

from robodiag.errors import ConfigError
from robodiag.testing import config_file


def load(group: str, name: str):
    node = OmegaConf.load(config_file(group, name))
    return node.robot if group == "robot" else node


def delta_twin(twin: dict | None = None, seed: int = 0):
    robot = load("robot", "delta_drv90l")
    if twin is not None:
        robot.twin = OmegaConf.merge(robot.twin, twin)
    return build_twin(robot, load("task", "delta_pick_place"), seed)


FIXED = {"robot_spread": {"mass": 0, "friction": 0, "belt_tension": 0, "backlash": 0},
         "drift": {"friction_cold": 0}, "per_cycle": {"timing_jitter": 0}}


def test_the_seed_is_the_robot_unit() -> None:
    a, b, c = delta_twin(seed=3).unit, delta_twin(seed=3).unit, delta_twin(seed=4).unit
    for key in ("mass", "friction", "belt_tension"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
        assert not np.allclose(getattr(a, key), getattr(c, key))
    # 1 % mass, 5 % friction, 10 % belt tension (1 sigma), no dead band by default
    spread = Variation.from_config({}).robot
    units = draw_unit(spread, 6, 0), *(draw_unit(spread, 6, s) for s in range(1, 200))
    mass = np.stack([u.mass for u in units])
    tension = np.stack([u.belt_tension for u in units])
    assert mass.std() == pytest.approx(0.01, rel=0.15)
    assert tension.std() == pytest.approx(0.1, rel=0.15)
    assert all(np.all(u.backlash == 0) for u in units)


def test_the_feedforward_is_the_models_at_every_physics_step_bit_for_bit() -> None:
    from robodiag.robot.control import feedforward

    for twin in (delta_twin(), build_twin(load("robot", "beagle2"),
                                          load("task", "beagle2_deploy"))):
        fine = twin.fine
        still = (np.diff(np.concatenate([fine.q, fine.qd, fine.qdd], axis=1), axis=0) == 0)
        assert still.all(axis=1).any()  # dwells: rows computed once per run of equal steps
        np.testing.assert_array_equal(
            twin.tau_ff, feedforward(twin.robot, fine.q, fine.qd, fine.qdd, "inverse_dynamics"))


def test_without_spread_and_drift_cycles_differ_only_by_sensor_noise() -> None:
    twin = delta_twin(FIXED)
    unit = twin.unit
    assert np.all(unit.mass == 1) and np.all(unit.friction == 1) and np.all(unit.backlash == 0)
    true = twin.run([], cycle_rngs(0, 0, 2)[0], start_min=0.0)
    np.testing.assert_array_equal(true.tau[0], true.tau[1])
    np.testing.assert_array_equal(true.q_link[0], true.q_link[1])
    sensors = load("sensors", "delta_drv90l")
    rec = simulate_recording(twin, sensors, [], 2, seed=0, stream=0)
    diff = rec.data[1] - rec.data[0]
    by_name = dict(zip(rec.channel_names, diff.T, strict=True))
    for j in range(1, 7):
        assert np.all(by_name[f"q_cmd_{j}"] == 0)
        assert np.all(by_name[f"q_fb_{j}"] == 0)  # noise-free encoder of the same motion
        # white noise 0.02 N·m quantised at 1 mN·m: the difference of two cycles is sqrt(2) x
        assert by_name[f"tau_fb_{j}"].std() == pytest.approx(0.02 * math.sqrt(2), rel=0.1)
        assert by_name[f"qd_fb_{j}"].std() == pytest.approx(5e-4 * math.sqrt(2), rel=0.1)
    assert by_name["acc_z"].std() == pytest.approx(0.02 * math.sqrt(2), rel=0.1)


def test_friction_falls_as_the_gearboxes_warm_up() -> None:
    """Friction factor 1 + friction_cold exp(-t / tau): the extra motion torque of joint 1 (the
    largest friction share) at t minutes, against a warm robot, falls by exp(-t / tau)."""
    twin = delta_twin()
    drift = twin.variation.drift
    assert (drift.friction_cold, drift.time_constant_min) == (0.3, 30.0)
    for t in (0.0, 30.0, 90.0):
        np.testing.assert_allclose(twin.friction_factors(t),
                                   twin.unit.friction * (1 + 0.3 * math.exp(-t / 30.0)))
    moving = np.abs(twin.traj.qd[:, 0]) > 0.05

    def tau1(minutes: float) -> float:  # the same cycle (fresh generators) at `minutes`
        rng = cycle_rngs(0, 0, 1)[0]
        return float(np.abs(twin.run([], rng, start_min=minutes).tau[0, moving, 0]).mean())

    cold, tc, warm, hot = tau1(0.0), tau1(30.0), tau1(300.0), tau1(1e5)
    assert cold > 1.2 * warm  # measured 1.29 x
    # torque is nearly linear in the friction factor (measured 0.354 against e^-1 = 0.368)
    assert (tc - hot) / (cold - hot) == pytest.approx(math.exp(-1.0), rel=0.06)
    assert (warm - hot) < 1e-3 * (cold - hot)


def test_acquisitions_follow_each_other_in_operating_time() -> None:
    twin = delta_twin()
    assert twin.cycle_minutes == pytest.approx(2411 * 0.006 / 60)
    two = twin.run([], cycle_rngs(0, 0, 2)[0], start_min=0.0)
    second = twin.run([], cycle_rngs(0, 0, 2)[0][1:], start_min=twin.cycle_minutes)
    np.testing.assert_array_equal(two.tau[1], second.tau[0])


@pytest.mark.parametrize(
    ("twin", "message"),
    [
        ({"robot_spread": {"mas": 0.01}},
         r"unknown key 'robot.twin.robot_spread.mas'; allowed: backlash, "),
        ({"robot_spread": {"friction": -0.05}},
         r"robot.twin.robot_spread.friction must be a finite number >= 0, got -0.05"),
        ({"robot_spread": {"belt_tension": float("nan")}},
         r"robot.twin.robot_spread.belt_tension must be a finite number >= 0"),
        ({"drift": {"friction_hot": 0.1}},
         r"unknown key 'robot.twin.drift.friction_hot'"),
        ({"drift": {"friction_cold": -0.3}}, r"robot.twin.drift.friction_cold must be .* >= 0"),
        ({"drift": {"time_constant_min": 0}}, r"robot.twin.drift.time_constant_min must be > 0"),
        ({"spread": {"mass": 0.01}}, r"unknown key 'robot.twin.spread'; allowed: "
                                     r"drift, per_cycle, robot_spread, timestep, "
                                     r"torque_noise, torque_ripple"),
    ],
)
def test_bad_variation_config_is_one_line_naming_the_key(twin: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        delta_twin(twin)
    assert "\n" not in str(info.value)


def test_counts_per_rev_is_the_motor_encoder_resolution() -> None:
    robot = delta_twin(FIXED).robot
    plan = channel_plan({"channels": [{"kind": "q_fb", "counts_per_rev": 1280000}]}, robot, 0.006)
    gears = [j.gear_ratio for j in robot.chain.joints]
    assert [p["resolution"] for p in plan] == pytest.approx(
        [2 * math.pi / (1280000 * g) for g in gears], rel=1e-15)
    assert plan[4]["resolution"] == pytest.approx(9.817e-8, rel=1e-3)  # 20 bit, gear 50
    # a link-side encoder counts link turns: no gear ratio
    link = channel_plan({"channels": [{"kind": "q_fb", "counts_per_rev": 1280000,
                                       "source": "link"}]}, robot, 0.006)
    assert [p["resolution"] for p in link] == pytest.approx([2 * math.pi / 1280000] * 6,
                                                            rel=1e-15)
    # a q_motor channel reads the rotor whatever its source: the motor encoder's counts
    rotor = channel_plan({"channels": [{"kind": "q_motor", "counts_per_rev": 1280000,
                                        "source": "link"}]}, robot, 0.006)
    assert [p["resolution"] for p in rotor] == pytest.approx([p["resolution"] for p in plan],
                                                             rel=1e-15)
    # the configured delta encoders: readings on the count grid, within half a count
    twin = delta_twin(FIXED)
    rec = simulate_recording(twin, load("sensors", "delta_drv90l"), [], 1, seed=0, stream=0)
    true = twin.run([], cycle_rngs(0, 0, 1)[0], start_min=0.0).q_motor[0, :, 4]
    step = 2 * math.pi / (1280000 * 50)
    q = rec.channel("q_fb_5")[0]
    np.testing.assert_allclose(q / step, np.round(q / step), atol=1e-6)
    assert np.abs(q - true).max() <= 0.5 * step + 1e-12


@pytest.mark.parametrize(
    "group",
    [
        {"kind": "tau_fb", "counts_per_rev": 1000},
        {"kind": "q_cmd", "counts_per_rev": 1000},
        {"kind": "q_fb", "counts_per_rev": 1000, "resolution": 1e-5},
    ],
)
def test_counts_per_rev_only_on_motor_encoders_instead_of_resolution(group: dict) -> None:
    robot = delta_twin(FIXED).robot
    with pytest.raises(ConfigError, match="counts_per_rev is the motor encoder's resolution"):
        channel_plan({"channels": [group]}, robot, 0.006)


@pytest.mark.parametrize("counts", [0, 1.5, True, "many"])
def test_counts_per_rev_must_be_a_positive_integer(counts) -> None:
    robot = delta_twin(FIXED).robot
    with pytest.raises(ConfigError, match="counts_per_rev must be an integer >= 1"):
        channel_plan({"channels": [{"kind": "q_fb", "counts_per_rev": counts}]}, robot, 0.006)


def test_jitter_beyond_a_third_of_the_physics_step_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"robot.twin.per_cycle.timing_jitter 0.0002 s is more "
                                          r"than a third of the physics step 0.0005 s"):
        delta_twin({"per_cycle": {"timing_jitter": 2e-4}})


def test_variation_and_start_times_are_judged_before_any_stage_runs() -> None:
    from robodiag.registry import get_stage
    from robodiag.testing import compose

    checks = {name: get_stage(name).check for name in
              ("sim.acquire", "sim.acquire_evaluation", "sim.acquire_diagnostic")}
    for overrides, stage, message in (
        (["acquire.evaluation.start_min=-5"], "sim.acquire_evaluation",
         r"acquire.evaluation.start_min must be a number of minutes in \[0, 1e7\)"),
        (["acquire.start_min=-5"], "sim.acquire", r"acquire.start_min must be"),
        (["acquire.start_min=-5"], "sim.acquire_diagnostic", r"acquire.start_min must be"),
        (["++robot.twin.per_cycle.timing_jitter=-1"], "sim.acquire",
         r"robot.twin.per_cycle.timing_jitter must be a finite number >= 0"),
        (["++robot.twin.torque_ripple.periods=2.5"], "sim.acquire_evaluation",
         r"robot.twin.torque_ripple.periods: expected int, got 2.5"),
    ):
        cfg = compose(["+robot=delta_drv90l", *overrides])
        with pytest.raises(ConfigError, match=message):
            checks[stage](cfg)
