"""Motion planner, controller gains and the rigid closed-loop simulation."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from robodiag.errors import ConfigError
from robodiag.robot import closed_loop, controller_gains, load_robot, plan
from robodiag.testing import config_file


def load(group: str, name: str):
    node = OmegaConf.load(config_file(group, name))
    return node.robot if group == "robot" else node


def test_beagle2_deploy_follows_the_waypoints_by_ik() -> None:
    robot = load_robot(load("robot", "beagle2"))
    task = load("task", "beagle2_deploy")
    traj = plan(robot, task)
    assert traj.q.shape == (5000, 3) and traj.sample_time == pytest.approx(0.001)
    ee = robot.ee_position(traj.q)
    waypoints = np.asarray(task.waypoints)
    np.testing.assert_allclose(ee[0, :2], waypoints[0, :2], atol=1e-9)
    np.testing.assert_allclose(ee[-1, :2], waypoints[-1, :2], atol=1e-9)
    # orientation phi = q1 + q2 + q3 follows the waypoints too
    assert np.degrees(traj.q[-1].sum()) == pytest.approx(waypoints[-1, 2], abs=1e-6)
    # planned joint rates are the derivative of the planned angles
    numeric = np.gradient(traj.q, traj.t, axis=0)
    assert np.abs(numeric - traj.qd)[5:-5].max() < 1e-3
    assert np.abs(traj.qd).max() > 0.1  # it moves


def test_delta_pick_place_is_2411_samples_and_smooth() -> None:
    robot = load_robot(load("robot", "delta_drv90l"))
    task = load("task", "delta_pick_place")
    traj = plan(robot, task)
    assert traj.q.shape == (2411, 6) and traj.sample_time == pytest.approx(0.006)
    np.testing.assert_allclose(np.degrees(traj.q[0]), task.waypoints_deg[0], atol=1e-9)
    np.testing.assert_allclose(np.degrees(traj.q[-1]), task.waypoints_deg[-1], atol=1e-9)
    np.testing.assert_allclose(np.gradient(traj.q, traj.t, axis=0), traj.qd, atol=2e-3)
    np.testing.assert_allclose(np.gradient(traj.qd, traj.t, axis=0), traj.qdd, atol=2e-2)
    fine = plan(robot, task, sample_time=0.0005)  # the same motion, denser
    assert len(fine.t) == 2411 * 12
    np.testing.assert_allclose(fine.q[::12], traj.q, atol=1e-12)


def test_evaluation_sweep_moves_one_joint_at_a_time() -> None:
    robot = load_robot(load("robot", "delta_drv90l"))
    task = load("task", "delta_evaluation")
    traj = plan(robot, task)
    assert sorted(traj.segments) == [1, 2, 3, 4, 5, 6]
    speed = np.radians(task.speed_deg_s)
    for joint, (lo, hi) in traj.segments.items():
        seg = traj.qd[lo:hi]
        moving = np.abs(seg).max(axis=0) > 1e-9
        assert moving.tolist() == [j == joint - 1 for j in range(6)]
        # constant speed out and back at the configured speed
        assert np.abs(seg[:, joint - 1]).max() == pytest.approx(speed, rel=1e-6)
        plateau = np.isclose(np.abs(seg[:, joint - 1]), speed, rtol=1e-9)
        assert plateau.mean() > 0.5
        # back home at the end of its segment
        np.testing.assert_allclose(traj.q[hi - 1], np.radians(task.home_deg), atol=1e-9)


def test_bad_task_is_a_config_error() -> None:
    robot = load_robot(load("robot", "beagle2"))
    task = OmegaConf.to_container(load("task", "beagle2_deploy"))
    task["waypoints"][1] = [2.0, 0.0, 0.0]
    with pytest.raises(ConfigError, match="out of reach"):
        plan(robot, task)
    task = OmegaConf.to_container(load("task", "beagle2_deploy"))
    task["move_times"] = [3.0, 3.0, 3.0]
    with pytest.raises(ConfigError, match="after the cycle"):
        plan(robot, task)
    with pytest.raises(ConfigError, match="unknown task.type"):
        plan(robot, {"type": "dance", "sample_time": 0.001, "samples": 10})


def test_closed_loop_tracks_and_feels_parameter_changes() -> None:
    robot = load_robot(load("robot", "beagle2"))
    task = OmegaConf.to_container(load("task", "beagle2_deploy"))
    traj = plan(robot, task)
    gains = controller_gains(robot)
    heavy = robot.with_parameters(mass_scale=1.3)
    result = closed_loop(robot, traj, gains, variants=[robot, heavy])
    assert result.q.shape == (2, 5000, 3)
    err = np.abs(result.q - traj.q[None]).max(axis=(1, 2))
    assert err[0] < np.radians(0.5)  # nominal model: tight tracking (feedforward + PD)
    assert err[1] > 3 * err[0]  # the heavier arm tracks worse
    # the nominal closed loop's torque is close to the model feedforward
    ff = robot.rnea(traj.q, traj.qd, traj.qdd)
    assert np.abs(result.tau[0] - ff).mean() < 0.1 * np.abs(ff).mean()


def test_gains_from_bandwidth() -> None:
    robot = load_robot(load("robot", "delta_drv90l"))
    gains = controller_gains(robot)
    m = np.diagonal(robot.mass_matrix(np.zeros(6)))
    w = 2 * np.pi * np.asarray(robot.config["controller"]["bandwidth_hz"])
    np.testing.assert_allclose(gains.kp, m * w**2)
    np.testing.assert_allclose(gains.kd, 2 * w * m)
    with pytest.raises(ConfigError, match="feedforward"):
        controller_gains(robot, {"feedforward": "magic"})


def blend_path_by_masks(points: np.ndarray, sched, t: np.ndarray):
    """The straightforward blend: every move evaluated on every sample, later moves win."""
    from robodiag.robot.motion import min_jerk

    x = np.broadcast_to(points[0], (len(t), points.shape[1])).copy()
    v, a = np.zeros_like(x), np.zeros_like(x)
    for k, (start, length) in enumerate(sched):
        delta = points[k + 1] - points[k]
        s, ds, dds = min_jerk((t - start) / length)
        after = t >= start
        x[after] = points[k] + s[after, None] * delta
        inside = after & (t <= start + length)
        v[inside] = ds[inside, None] * delta / length
        a[inside] = dds[inside, None] * delta / length**2
    return x, v, a


def test_blend_path_equals_every_move_on_every_sample_bit_for_bit() -> None:
    """Each move is evaluated on the samples it sets only; the path is the same, also with
    overlapping moves (a negative dwell) and moves that end on a sample."""
    from robodiag.robot.motion import _blend_path

    rng = np.random.default_rng(0)
    for trial in range(60):
        moves = int(rng.integers(1, 5))
        points = rng.standard_normal((moves + 1, 3))
        dt = (0.0005, 0.006)[trial % 2]
        t = np.arange(int(rng.integers(2, 800))) * dt
        start, sched = float(rng.uniform(-0.1, 0.3)), []
        for _ in range(moves):
            length = round(float(rng.uniform(0.01, 0.8)) / dt) * dt + dt
            sched.append((start, length))
            start += length + float(rng.choice([0.0, 2 * dt, -0.5 * length]))
        for got, want in zip(_blend_path(points, sched, t), blend_path_by_masks(points, sched, t),
                             strict=True):
            assert got.tobytes() == want.tobytes()
