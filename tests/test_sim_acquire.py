"""Stages sim.acquire / sim.acquire_evaluation on composed configs, and the CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.paths import conf_dir
from robodiag.registry import get_stage

ROOT = Path(__file__).resolve().parents[1]
KEYS = ("robot", "task", "sensors", "fault", "acquire")


def compose(overrides: list[str]):
    """The composed config of `overrides`, restricted to the keys the sim stages read."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from robodiag.schema import register_configs

    register_configs()
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        cfg = hydra_compose("config", overrides=overrides)
    return OmegaConf.create({k: cfg.get(k) for k in KEYS})


def ctx(tmp_path: Path, name: str = "sim.acquire") -> StageContext:
    return StageContext(stage="acquire", plugin=name, run_dir=tmp_path, quiet=True)


def acquire(cfg, tmp_path: Path) -> dict:
    return get_stage("sim.acquire").fn({}, cfg, ctx(tmp_path))


def test_delta_acquire_makes_labelled_cycles_with_the_19_channels(tmp_path: Path) -> None:
    cfg = compose(["+robot=delta_drv90l", "acquire.reference_cycles=2", "acquire.cycles=2"])
    assert cfg.fault.faults[0].name == "friction"  # the robot's default fault scenario
    out = acquire(cfg, tmp_path)
    ref, rec = out["reference"], out["recordings"]
    assert ref.data.shape[:2] == (2, 2411) and rec.data.shape[:2] == (2, 2411)
    assert ref.sample_time == pytest.approx(0.006)
    for j in range(1, 7):  # 6 angle, 6 velocity and 6 torque errors derivable + accelerometer
        for kind in ("q_cmd", "q_fb", "qd_cmd", "qd_fb", "tau_fb"):
            assert rec.has(f"{kind}_{j}")
    assert rec.has("acc_z") and len(rec.channels) >= 19
    assert (
        list(ref.labels["condition"]) == ["normal"] * 2
        and list(ref.labels["fault"]) == ["none"] * 2
    )
    assert list(rec.labels["fault"]) == ["friction"] * 2 and rec.labels["severity"][0] == 2.0
    assert rec.truth_components == ("J5",) and rec.truth.all()
    assert ref.truth.shape == (2, 2411, 0)
    assert len(set(ref.labels["seed"]) | set(rec.labels["seed"])) == 4
    # the accelerometer reads gravity plus motion; the torques are physical
    assert 5.0 < ref.channel("acc_z").mean() < 11.0
    assert np.abs(ref.channel("tau_fb_2")).mean() > 5.0
    assert out["summary"] == {"cycles": 2, "reference_cycles": 2, "samples": 2411, "channels": 31}


def test_beagle2_acquire_is_5_s_at_1_khz_with_the_end_effector(tmp_path: Path) -> None:
    cfg = compose(["+robot=beagle2", "acquire.reference_cycles=1", "acquire.cycles=1"])
    out = acquire(cfg, tmp_path)
    rec = out["recordings"]
    assert rec.n_samples == 5000 and rec.sample_time == pytest.approx(0.001)
    for name in ("ee_x", "ee_y", "ee_vx", "ee_vy", "q_cmd_3", "qd_fb_1", "tau_fb_2"):
        assert rec.has(name)
    assert set(rec.truth_components) == {"C", "J1", "J3", "L2"}
    # the measured end-effector is where the kinematics puts the measured joints
    from robodiag.robot import load_robot

    robot = load_robot(cfg.robot)
    q = np.stack([rec.channel(f"q_fb_{j}")[0] for j in (1, 2, 3)], axis=1)
    healthy = ~rec.truth[0].any(axis=1)
    ee = robot.ee_position(q)[healthy, :2]
    measured = np.stack([rec.channel("ee_x")[0], rec.channel("ee_y")[0]], axis=1)[healthy]
    assert np.abs(ee - measured).mean() < 3e-3  # camera noise 0.5 mm, encoder noise


def test_same_seed_same_cycles_new_seed_new_cycles(tmp_path: Path) -> None:
    base = ["+robot=beagle2", "fault=none", "acquire.reference_cycles=1", "acquire.cycles=1"]
    a = acquire(compose(base), tmp_path)["reference"]
    b = acquire(compose(base), tmp_path)["reference"]
    c = acquire(compose([*base, "acquire.seed=1"]), tmp_path)["reference"]
    np.testing.assert_array_equal(a.data, b.data)
    assert not np.allclose(a.channel("tau_fb_1"), c.channel("tau_fb_1"))
    assert a.labels["seed"][0] != c.labels["seed"][0]


def test_one_seed_is_one_robot_unit_in_every_recording(tmp_path: Path, monkeypatch) -> None:
    """reference, recordings, evaluation and diagnostic operations of one acquire.seed are
    simulated on the same robot unit (its manufacturing draw); another seed is another unit."""
    import robodiag_sim.twin as twin_module

    units: list = []
    draw = twin_module.draw_unit

    def spy(spread, n: int, seed: int):
        units.append((seed, draw(spread, n, seed)))
        return units[-1][1]

    monkeypatch.setattr(twin_module, "draw_unit", spy)
    base = ["+robot=delta_drv90l", "acquire.reference_cycles=1", "acquire.cycles=1",
            "acquire.evaluation.original=1", "acquire.evaluation.current=1",
            "acquire.evaluation.joints=[5]", "acquire.diagnostic.operations=1",
            "acquire.diagnostic.current=1"]
    for seed in (5, 6):
        cfg = compose([*base, f"acquire.seed={seed}"])
        acquire(cfg, tmp_path)
        for name in ("sim.acquire_evaluation", "sim.acquire_diagnostic",
                     "sim.acquire_diagnostic_current"):
            get_stage(name).fn({}, cfg, ctx(tmp_path, name))
    # every stage draws its unit from acquire.seed (the draw is a function of the seed alone)
    assert [s for s, _ in units] == [5] * 4 + [6] * 4
    five, six = units[0][1], units[-1][1]
    for key in ("mass", "friction", "belt_tension"):
        assert not np.allclose(getattr(five, key), getattr(six, key))


def test_recordings_follow_the_reference_in_operating_time(tmp_path: Path) -> None:
    cfg = compose(["+robot=delta_drv90l", "fault=none", "acquire.reference_cycles=2",
                   "acquire.cycles=1", "acquire.start_min=0"])
    out = acquire(cfg, tmp_path)
    ref, rec = out["reference"], out["recordings"]
    cycle = 2411 * 0.006 / 60
    assert ref.meta["start_min"] == 0.0 and rec.meta["start_min"] == pytest.approx(2 * cycle)
    # cold start: friction falls over the cycles, so does the joint-1 torque
    tau = [np.abs(ref.channel("tau_fb_1")[k]).mean() for k in (0, 1)]
    tau.append(np.abs(rec.channel("tau_fb_1")[0]).mean())
    assert tau[0] > tau[1] > tau[2]


def test_acquire_loads_a_recording_file_instead(tmp_path: Path) -> None:
    cfg = compose(["+robot=beagle2", "acquire.reference_cycles=1", "acquire.cycles=1"])
    sim = acquire(cfg, tmp_path)
    from robodiag.recording import Recording

    both = Recording.concat([sim["reference"], sim["recordings"]])
    path = both.save(tmp_path / "logs.npz")
    cfg.acquire.path = str(path)
    out = acquire(cfg, tmp_path)
    assert out["recordings"].n_cycles == 2 and out["reference"].n_cycles == 1
    np.testing.assert_array_equal(out["reference"].data, sim["reference"].data)
    # a file that lacks a configured channel is refused
    path2 = both.select_channels([n for n in both.channel_names if n != "ee_y"]).save(
        tmp_path / "short.npz"
    )
    cfg.acquire.path = str(path2)
    with pytest.raises(DataError, match="lacks channel"):
        acquire(cfg, tmp_path)


def test_evaluation_operations_layout(tmp_path: Path) -> None:
    cfg = compose(
        [
            "+robot=delta_drv90l",
            "fault=belt_looseness_j5",
            "acquire.evaluation.original=2",
            "acquire.evaluation.current=1",
            "acquire.evaluation.joints=[4,5]",
        ]
    )
    cfg = OmegaConf.create({k: cfg[k] for k in ("robot", "sensors", "fault", "acquire")})
    out = get_stage("sim.acquire_evaluation").fn({}, cfg, ctx(tmp_path, "sim.acquire_evaluation"))
    orig, cur = out["eval_original"], out["eval_current"]
    assert orig.n_cycles == 2 and cur.n_cycles == 1
    segments = orig.meta["segments"]
    assert list(segments) == ["4", "5"]
    (a4, b4), (a5, b5) = segments["4"], segments["5"]
    assert b4 == a5 and b5 == orig.n_samples
    qd = orig.channel("qd_cmd_5")[0]
    assert np.abs(qd[a4:b4]).max() == 0 and np.abs(qd[a5:b5]).max() > 0.5
    assert cur.labels["fault"][0] == "belt_looseness" and cur.truth.all()

    def band(rec, lo: float, hi: float) -> np.ndarray:
        acc = rec.channel("acc_z")[:, a5:b5]
        spec = np.abs(np.fft.rfft(acc - acc.mean(axis=1, keepdims=True), axis=1))
        f = np.fft.rfftfreq(b5 - a5, rec.sample_time)
        return np.sqrt((spec[:, (f >= lo) & (f < hi)] ** 2).sum(axis=1))

    # the loose belt (5 % tension, dead band) moves the joint-5 belt mode from 69 to 46 Hz
    # (linearised, tests/bench_twin_physics.py) and knocks at every reversal: the accelerometer
    # band energy from the new mode up rises (measured 1.38x at 41-52 Hz, 1.35x at 52-60 Hz,
    # 1.29x at 60-75 Hz); below it the motor's torque-ripple lines dominate (0.99x at 35-41 Hz)
    def rise(lo: float, hi: float) -> float:
        return float(band(cur, lo, hi).min() / band(orig, lo, hi).max())

    assert rise(41, 52) > 1.2
    assert rise(52, 60) > 1.2
    assert rise(41, 52) > 1.2 * rise(35, 41)


def test_missing_evaluation_task_is_a_config_error(tmp_path: Path) -> None:
    cfg = compose(["+robot=beagle2"])
    cfg = OmegaConf.create({k: cfg[k] for k in ("robot", "sensors", "fault", "acquire")})
    with pytest.raises(ConfigError, match="acquire.evaluation.task is missing"):
        get_stage("sim.acquire_evaluation").fn({}, cfg, ctx(tmp_path))


def test_physics_step_must_divide_the_sample_time(tmp_path: Path) -> None:
    cfg = compose(["+robot=delta_drv90l", "robot.twin.timestep=0.0007"])
    with pytest.raises(ConfigError, match="not a whole multiple of the physics step"):
        acquire(cfg, tmp_path)


def run_cli(args: list[str], tmp_path: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    common = [
        f"hydra.run.dir={tmp_path / 'run'}",
        f"tracking.path={tmp_path / 'mlflow.db'}",
        f"tracking.artifacts={tmp_path / 'mlartifacts'}",
        "quiet=true",
    ]
    return subprocess.run(
        [sys.executable, "-m", "robodiag", *args, *common],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=300,
    )


def test_cli_bad_input_is_one_line_and_exit_2(tmp_path: Path, robodiag_cli, tracking_args,
                                              run_dir_args) -> None:
    # (negative severity and a step that does not divide the sample time: in-process tests)
    cases = [
        (["fault.faults.0.joint=7"], "joint 7 does not exist"),
        (["+robot.file=/no/such/robot.urdf"], "robot.file '/no/such/robot.urdf' does not exist"),
    ]
    for extra, message in cases:
        proc = robodiag_cli("+robot=delta_drv90l", "+stage=acquire", *extra, *tracking_args,
                            *run_dir_args)
        errors = [line for line in proc.stderr.splitlines() if "error" in line.lower()]
        assert proc.returncode == 2, proc.stderr
        assert len(errors) == 1 and message in errors[0], proc.stderr
        assert "Traceback" not in proc.stderr
        assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_cli_delta_acquire_30_normal_cycles(tmp_path: Path) -> None:
    proc = run_cli(["+robot=delta_drv90l", "+stage=acquire"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["reference_cycles"] == 30 and summary["samples"] == 2411
    assert summary["channels"] >= 19


def test_config_typos_are_named(tmp_path: Path) -> None:
    cfg = compose(["+robot=beagle2", "+acquire.cycels=3"])
    with pytest.raises(ConfigError, match=r"unknown key 'acquire.cycels'"):
        acquire(cfg, tmp_path)
    cfg = compose(["+robot=beagle2", "+robot.gravty=[0,0,0]"])
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['gravty'\] in robot 'beagle2'"):
        acquire(cfg, tmp_path)
    cfg = compose(["+robot=beagle2", "+task.move_time=1.0"])
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['move_time'\] in task"):
        acquire(cfg, tmp_path)
    cfg = compose(["+robot=beagle2", "sensors.channels.0.kind=q_cmdd"])
    with pytest.raises(ConfigError, match="kind 'q_cmdd' is not simulated"):
        acquire(cfg, tmp_path)


def test_unstable_twin_is_reported_not_returned(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    cfg = compose(
        ["+robot=delta_drv90l", "robot.joints.4.belt.stiffness=1e9", "acquire.reference_cycles=1"]
    )
    # judged from the linearised physics step before any cycle runs (robodiag_sim.stability)
    with pytest.raises(ConfigError, match="is unstable at robot.twin.timestep=0.0005 s.*belt"):
        acquire(cfg, tmp_path)
