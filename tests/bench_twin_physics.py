"""The twin-physics figures of docs/results.md: healthy vs friction_j5 vs belt_looseness_j5.

Run: python -m pytest tests/bench_twin_physics.py -m benchmark -s

Defaults of conf/robot/delta_drv90l.yaml, acquire.seed 0 (one robot unit), acquire.start_min's
default (60 min: a warm robot). Figures:

- pick-and-place cycle (3 cycles per condition, true twin signals): mean |tau5| while joint 5
  moves (|qd5| > 0.05 rad/s), RMS of the link-side and the motor-side joint-5 error
  (q - q_planned, mdeg), RMS of the joint-5 motor torque (tau_fb_5, link units);
- the joint-5 Coulomb friction of the twin's MuJoCo model (the joint's own + the pulley
  bearings' at the belt's tension, times the unit's and drift's friction factor): the actuator's
  force limit;
- the joint-5 belt mode: eigenvalues of MuJoCo's finite-difference linearisation of one physics
  step (``mjd_transitionFD``) at the start pose, belts preloaded by gravity, both joint-5 bodies
  turning at 0.5 rad/s (so the Coulomb friction is saturated, not a stiff damper); s = ln(z)/dt,
  the mode is the oscillatory eigenvector with the largest rotor-minus-link participation; its
  damped frequency |Im s|/2pi. The belt is piecewise linear, so the mode is given per regime by
  setting the belt stretch: "taut" (both spans carry: |stretch| below the slack span's limit),
  "slack" (only the tight span), and for the loose belt "loaded" (its gravity preload);
- paper Fig. 13 lines: Hann-windowed amplitude (robodiag_ml.features.line_amplitudes) of acc_z,
  tau_fb_5 and q_err_5 at 38 and 68 Hz in the joint-5 evaluation sweep
  (sim.acquire_evaluation, acquire.evaluation.joints=[5], 3 operations each).
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from omegaconf import OmegaConf

from robodiag.testing import config_file

CONDITIONS = ("none", "friction_j5", "belt_looseness_j5")


def _load(group: str, name: str):
    node = OmegaConf.load(config_file(group, name))
    return node.robot if group == "robot" else node


def _belt_mode(twin, params, stretch: float | None, start_min: float) -> float:
    """Damped frequency (Hz) of the joint-5 belt mode, linearised; nan if none oscillates."""
    import mujoco

    m = twin.model(twin.gains, twin.friction_factors(start_min), params)
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, twin.initial_state(m, d, params), mujoco.mjtState.mjSTATE_FULLPHYSICS)
    link, rotor = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ("j5", "rotor5"))
    if stretch is not None:
        d.qpos[m.jnt_qposadr[link]] = d.qpos[m.jnt_qposadr[rotor]] - stretch
    d.qvel[m.jnt_dofadr[link]] = d.qvel[m.jnt_dofadr[rotor]] = 0.5
    ctrl = twin.controls([], twin.gains)[0]
    d.ctrl[:] = ctrl
    mujoco.mj_forward(m, d)
    size = 2 * m.nv + m.na
    a = np.zeros((size, size))
    mujoco.mjd_transitionFD(m, d, 1e-7, True, a, None, None, None)
    z, vec = np.linalg.eig(a)
    s = np.log(z.astype(complex)) / m.opt.timestep
    part = np.abs(vec[m.jnt_dofadr[rotor]] - vec[m.jnt_dofadr[link]])
    part = part / np.linalg.norm(vec[: m.nv], axis=0)
    osc = (s.imag > 2 * np.pi * 5) & (part > 0.5)
    if not osc.any():
        return float("nan")
    best = np.flatnonzero(osc)[np.argmax(part[osc])]
    return float(abs(s[best].imag) / (2 * np.pi))


def _coulomb5(twin, params, start_min: float) -> float:
    import mujoco

    m = twin.model(twin.gains, twin.friction_factors(start_min), params)
    return float(m.actuator_forcerange[
        mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "friction5"), 1])


def _evaluation_lines() -> dict[str, np.ndarray]:
    """Mean line amplitudes (lines 38, 68 Hz) x (acc_z, tau_fb_5, q_err_5) per condition."""
    from hydra import compose, initialize_config_dir
    from robodiag_ml.features import line_amplitudes, signals

    from robodiag.context import StageContext
    from robodiag.paths import conf_dir
    from robodiag.registry import get_stage
    from robodiag.schema import register_configs

    register_configs()
    out = {}
    for name in CONDITIONS[1:]:
        with initialize_config_dir(str(conf_dir()), version_base="1.3"):
            cfg = compose("config", overrides=[
                "+robot=delta_drv90l", f"fault={name}", "acquire.evaluation.original=3",
                "acquire.evaluation.current=3", "acquire.evaluation.joints=[5]"])
        cfg = OmegaConf.create({k: cfg[k] for k in ("robot", "sensors", "fault", "acquire")})
        ctx = StageContext("bench", "sim.acquire_evaluation", "/tmp", quiet=True)
        recs = get_stage("sim.acquire_evaluation").fn({}, cfg, ctx)
        for key, rec in (("none", recs["eval_original"]), (name, recs["eval_current"])):
            x = signals(rec, ["acc_z", "tau_fb_5", "q_err_5"])
            out[key] = np.stack([line_amplitudes(x[..., c], rec.sample_time,
                                                 np.array([38.0, 68.0])).mean(axis=0)
                                 for c in range(3)], axis=-1)
    return out


@pytest.mark.benchmark
def test_bench_twin_physics() -> None:
    from robodiag_sim.acquire import build_twin, cycle_rngs
    from robodiag_sim.faults import TwinParams, build_faults
    from robodiag_sim.mjcf_twin import belt_springs
    from robodiag_sim.sensors import channel_plan, measure
    from robodiag_sim.settings import AcquireSettings

    started = time.perf_counter()
    start_min = AcquireSettings().start_min
    twin = build_twin(_load("robot", "delta_drv90l"), _load("task", "delta_pick_place"), 0)
    joint = twin.robot.chain.joints[4]
    q5 = twin.traj.q[None, :, 4]
    moving = np.abs(twin.traj.qd[:, 4]) > 0.05
    plan = channel_plan(_load("sensors", "delta_drv90l"), twin.robot, twin.sample_time)
    rms = lambda x: float(np.sqrt(np.mean(x**2)))  # noqa: E731
    rows = {}
    for name in CONDITIONS:
        node = _load("fault", name) if name != "none" else {"faults": []}
        faults = build_faults(node, twin.robot)
        rngs, _ = cycle_rngs(0, 1, 3)  # acquire.seed 0, the recordings' stream
        sig = twin.run(faults, rngs, start_min=start_min)
        measured = measure(sig, plan, rngs)  # the sensors, as simulate_recording measures them
        params = TwinParams(6)
        for f in faults:
            f.apply(params)
        tension, band = twin.belt_state(params)
        k_taut, limit = belt_springs(joint, tension[4])
        taut = 0.5 * limit / k_taut  # inside the slack span's linear range
        slack = 3.0 * limit / k_taut + band[4]
        rows[name] = {
            "tau5": float(np.abs(sig.tau[:, moving, 4]).mean()),
            "link": np.degrees(rms(sig.q_link[..., 4] - q5)) * 1e3,
            "motor": np.degrees(rms(sig.q_motor[..., 4] - q5)) * 1e3,
            "cur": rms(measured["tau_fb_5"]),
            "coulomb": _coulomb5(twin, params, start_min),
            "tension": float(tension[4]),
            "mode_taut": _belt_mode(twin, params, taut, start_min),
            "mode_slack": _belt_mode(twin, params, slack, start_min),
        }
    lines = _evaluation_lines()
    print(f"\n[bench] twin physics, delta_drv90l, acquire.seed 0, start_min {start_min:g}, "
          "3 cycles each (tests/bench_twin_physics.py)")
    header = (f"{'condition':<18} {'mean|tau5| N·m':>14} {'link err mdeg':>13} "
              f"{'motor err mdeg':>14} {'tau_fb_5 RMS':>12} {'tension':>7} {'coulomb5 N·m':>12} "
              f"{'mode Hz taut/slack':>18}")
    print(header)
    for name, r in rows.items():
        mode = f"{r['mode_taut']:.1f} / {r['mode_slack']:.1f}"
        print(f"{name:<18} {r['tau5']:>14.3f} {r['link']:>13.1f} {r['motor']:>14.1f} "
              f"{r['cur']:>12.3f} {r['tension']:>7.3f} {r['coulomb']:>12.3f} {mode:>18}")
    print("  (mode: linearised at a belt stretch of half the slack span's linear range ('taut') "
          "and at 3x it beyond the dead band ('slack'); loose belt: slack-span limit "
          f"{0.5 * joint.belt.slack_torque * rows['belt_looseness_j5']['tension']:.3f} N·m, "
          "its taut span is in the dead band at the 'taut' stretch)")
    print(f"{'evaluation sweep':<18} {'acc_z 38/68 Hz':>20} {'tau_fb_5 38/68 Hz':>20} "
          f"{'q_err_5 38/68 Hz (mdeg)':>24}")
    for name in CONDITIONS:
        a = lines[name]
        print(f"{name:<18} {a[0, 0]:>9.4f} / {a[1, 0]:<8.4f} {a[0, 1]:>9.4f} / {a[1, 1]:<8.4f}"
              f" {np.degrees(a[0, 2]) * 1e3:>10.3f} / {np.degrees(a[1, 2]) * 1e3:<10.3f}")
    wall = time.perf_counter() - started
    print(f"  ({wall:.0f} s wall, load average {os.getloadavg()[0]:.1f})")

    h, f, b = rows["none"], rows["friction_j5"], rows["belt_looseness_j5"]
    # the physics direction: friction raises the motion torque and the tracking error
    assert f["tau5"] > 1.25 * h["tau5"] and f["motor"] > 2 * h["motor"]
    assert f["coulomb"] == pytest.approx(3 * h["coulomb"], rel=1e-9)  # severity 2: x3
    # loose belt: the link lags, the motor hardly; bearing friction falls with the tension
    assert b["link"] > 1.6 * h["link"] and abs(b["motor"] - h["motor"]) < 0.3 * h["motor"]
    assert b["coulomb"] < h["coulomb"] - 0.08 and abs(b["tau5"] - h["tau5"]) < 0.02 * h["tau5"]
    # the belt mode: near the paper's 68 Hz when healthy, lower (1/sqrt 2) once a span is slack
    assert 60 < h["mode_taut"] < 75 and b["mode_slack"] < 0.8 * h["mode_taut"]
    assert b["mode_slack"] == pytest.approx(h["mode_slack"], rel=0.05)
    # the loose belt raises the accelerometer's 38 Hz line (Fig. 13; measured 1.5x: the motor's
    # torque-ripple lines also sit in the healthy spectrum)
    assert lines["belt_looseness_j5"][0, 0] > 1.3 * lines["none"][0, 0]
