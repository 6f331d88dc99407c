"""FPDE benchmarks (run with ``pytest -m benchmark -s tests/bench_fpde.py``).

- speed: bounds + sensor check + interval filter + reasoning for one 5 s, 1 kHz, 3-joint
  motion of the Beagle 2 twin, against one vectorised kinematics pass over the same motion
  (the robot model's end-effector position and velocity) and a per-point loop over the same
  samples (the in-bounds test of every sample and variable), CPU time, in the same run (the
  kinematics pass and FPDE timed in turn, round after round): the ratios of the best times are
  asserted, the times printed;
- evaluation: >= 200 seeded random fault scenarios simulated by the MuJoCo twin (joint, link,
  sensor, several at once, healthy), FPDE reports scored per interval against the twin's truth;
  the scenarios are those of stage `sim.scenarios`.
"""

from __future__ import annotations

import functools
import os
import time
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from timed_rounds import in_turn

from robodiag.testing import compose, config_file

pytestmark = pytest.mark.benchmark


def node(group: str, name: str):
    cfg = OmegaConf.load(config_file(group, name))
    return cfg.robot if group == "robot" else cfg


def fpde_config(bounds: str = "kinematic"):
    cfg = compose(["+robot=beagle2", f"bounds={bounds}"])
    return OmegaConf.create({k: cfg[k] for k in ("robot", "bounds", "filter", "reaction", "fpde")})


def simulate_scenarios(tmp_path: Path, seed: int = 7):
    """The healthy reference and the `sim.scenarios` Recording (the scenarios `+stage=evaluate`
    judges) with scenario seed `seed`, both of the robot unit of the default acquire.seed."""
    from robodiag_sim.acquire import build_twin, simulate_recording, start_minutes
    from test_fpde_stages import run

    full = compose(["+robot=beagle2", f"scenarios.seed={seed}"])
    cfg = OmegaConf.create({k: full[k] for k in ("robot", "task", "sensors", "scenarios",
                                                  "acquire")})
    twin = build_twin(cfg.robot, cfg.task, int(cfg.acquire.seed))
    reference = simulate_recording(twin, cfg.sensors, [], 10, seed, 0,
                                   start_min=start_minutes(cfg.acquire))
    return reference, run("sim.scenarios", {}, cfg, tmp_path)["scenarios"]


def test_bench_speed_bounds_filter_reasoning_one_motion(tmp_path):
    from robodiag_fpde.engine import run_fpde
    from robodiag_fpde.settings import fpde_settings
    from robodiag_fpde.stages import bounds_bundle, healthy_residuals, planned_motion
    from robodiag_fpde.variables import ee_trajectory
    from robodiag_sim.acquire import build_twin, simulate_recording
    from robodiag_sim.faults import build_faults

    from robodiag.registry import create
    from robodiag.robot.model import load_robot

    cfg = fpde_config()
    twin = build_twin(cfg.robot, node("task", "beagle2_deploy"))
    sensors = node("sensors", "beagle2")
    ref = simulate_recording(twin, sensors, [], 4, 0, 0)
    faults = build_faults(OmegaConf.load(config_file("fault", "beagle2_case_study")), twin.robot)
    rec = simulate_recording(twin, sensors, faults, 1, 0, 1)
    robot = load_robot(cfg.robot)
    settings = fpde_settings(cfg)
    t, q, qd = planned_motion(ref, 3)
    bundle = bounds_bundle(create("bounds", "kinematic").fit(t, q, qd, robot), ref.sample_time,
                           robot.name)
    bundle["plan_q"], bundle["plan_qd"] = q, qd
    healthy_residuals(ref, bundle, robot, settings)
    params = {k: v for k, v in OmegaConf.to_container(cfg.bounds).items() if k != "name"}

    # the components are built from their config once, as the stage does per run; each run
    # fits the bounds and the components (sensor check, filter, reasoner) again
    bounds_gen = create("bounds", "kinematic", **params)
    parts = (create("filter", "interval"), create("reasoner", "component_based"),
             create("sensor_check", "plausibility", tolerance={"q_fb": 0.01}))

    def once(isolation: str) -> dict:
        b = bounds_gen.fit(t, q, qd, robot)
        bun = {**bounds_bundle(b, ref.sample_time, robot.name),
               **{k: bundle[k] for k in ("plan_q", "plan_qd", "plan_tau_ff", "gains_kp",
                                         "gains_kd", "residual_threshold")}}
        return run_fpde(rec, bun, robot, *parts, isolation=isolation)

    b = create("bounds", "kinematic", **params).fit(t, q, qd, robot)
    loop = 1000 * min(_timed(lambda: per_point_in_bounds(rec, b)) for _ in range(5))
    q_fb = rec.select_channels([f"q_fb_{i + 1}" for i in range(robot.n_joints)]).data
    qd_fb = rec.select_channels([f"qd_fb_{i + 1}" for i in range(robot.n_joints)]).data

    def kinematics_pass():
        return robot.ee_position(q_fb), robot.ee_velocity(q_fb, qd_fb)

    fused = 1000 * min(_timed(lambda: ee_trajectory(robot, q_fb, qd_fb, ("x", "y")))
                       for _ in range(15))
    # the reference and both isolations measured in turn, round after round, so that each
    # best time comes from the same minutes of the machine
    isolations = ("kinematic", "dynamic")
    for isolation in isolations:
        assert once(isolation)["fault_detected"][0]
    times = in_turn({"kinematics": kinematics_pass,
                     **{i: functools.partial(once, i) for i in isolations}}, ROUNDS, repeats=3)
    kinematics = 1000 * min(times["kinematics"])
    load = os.getloadavg()
    print(f"\nreferences (CPU time of this thread, load average {load[0]:.1f} {load[1]:.1f}):")
    print(f"  one vectorised kinematics pass over the motion (the robot model's ee_position and "
          f"ee_velocity of {q_fb.shape[1]} samples): best of {len(times['kinematics'])} "
          f"{kinematics:.1f} ms")
    print(f"  (FPDE's own pass of the tool point and its velocity: {fused:.1f} ms)")
    print(f"  per-point loop, in-bounds test of {t.size} samples x {len(b.variables_)} "
          f"variables: best of 5 {loop:.1f} ms")
    for isolation in isolations:
        best, median = 1000 * min(times[isolation]), 1000 * np.median(times[isolation])
        print(f"FPDE bounds+sensor check+filter+reasoning, 5 s 1 kHz 3 joints, "
              f"isolation={isolation}: best of {len(times[isolation])} {best:.1f} ms (median "
              f"{median:.1f} ms), {best / kinematics:.2f}x the kinematics pass (asserted <= "
              f"{KINEMATICS_PASSES}x), {best / fused:.1f}x FPDE's own pass, "
              f"{best / loop:.2f}x the per-point loop")
        # the whole engine costs no more than a few Python passes over the samples would
        assert best < 4 * loop, f"{best:.1f} ms >= 4x the per-point loop's {loop:.1f} ms"
        assert best <= KINEMATICS_PASSES * kinematics, (
            f"{best:.1f} ms > {KINEMATICS_PASSES}x the kinematics pass ({kinematics:.1f} ms)")


def test_bench_speed_on_held_out_scenarios(tmp_path):
    """FPDE per motion (``fpde.detect``'s engine, 32-cycle chunks) on the `sim.scenarios` of a
    seed the speed benchmark never uses (FPDE_BENCH_SPEED_SEED, default 29: joint, link,
    sensor, several-at-once and healthy motions), against the robot model's kinematics pass
    of one of those motions, timed in turn; printed, and asserted within the same bound."""
    from robodiag_fpde.stages import detect_recording
    from test_fpde_stages import run

    from robodiag.robot.model import load_robot

    seed = int(os.environ.get("FPDE_BENCH_SPEED_SEED", "29"))
    reference, scenarios = simulate_scenarios(tmp_path, seed)
    cfg = fpde_config()
    bounds = run("fpde.bounds", {"reference": reference}, cfg, tmp_path)["fpde_bounds"]
    robot = load_robot(cfg.robot)
    one = scenarios.select_cycles([0])
    q_fb = one.select_channels([f"q_fb_{i + 1}" for i in range(robot.n_joints)]).data
    qd_fb = one.select_channels([f"qd_fb_{i + 1}" for i in range(robot.n_joints)]).data

    def kinematics_pass():
        return robot.ee_position(q_fb), robot.ee_velocity(q_fb, qd_fb)

    def detect(isolation: str) -> None:
        cfg.fpde.isolation = isolation
        detect_recording(scenarios, bounds, cfg, keep_values=False)

    isolations = ("kinematic", "dynamic")
    times = in_turn({"kinematics": kinematics_pass,
                     **{i: functools.partial(detect, i) for i in isolations}}, 3,
                    repeats={"kinematics": 5, **{i: 1 for i in isolations}})
    kinematics = 1000 * min(times["kinematics"])
    load = os.getloadavg()
    print(f"\nheld out: {scenarios.n_cycles} scenarios of seed {seed}, load average "
          f"{load[0]:.1f}; one kinematics pass of a motion {kinematics:.1f} ms")
    for isolation in isolations:
        best = 1000 * min(times[isolation]) / scenarios.n_cycles
        print(f"  FPDE isolation={isolation}: {best:.1f} ms per motion, "
              f"{best / kinematics:.2f}x the pass (asserted <= {KINEMATICS_PASSES}x)")
        assert best <= KINEMATICS_PASSES * kinematics, (
            f"{best:.1f} ms a motion > {KINEMATICS_PASSES}x the pass ({kinematics:.1f} ms)")


#: Rounds of the speed benchmark: three times the reference, then three times each isolation.
ROUNDS = 8

#: Most times one kinematics pass over the motion that FPDE may take (bounds of the planned
#: motion, sensor check, filter, reasoning, and with dynamic isolation the joints' Newton-Euler
#: residuals on the faulty intervals); docs/benchmarks.md has the figures.
KINEMATICS_PASSES = 2.0


def _timed(fn) -> float:
    """CPU seconds of this thread (time the machine's other processes take is left out)."""
    start = time.thread_time()
    fn()
    return time.thread_time() - start


def per_point_in_bounds(rec, bounds) -> int:
    """The reference: a Python loop over every sample and variable of the bounds' values
    (the desired values stand in for the measured ones), counting those within bounds."""
    lower, upper, values = bounds.lower_.tolist(), bounds.upper_.tolist(), bounds.desired_.tolist()
    inside = 0
    for lo_row, hi_row, v_row in zip(lower, upper, values, strict=True):
        for lo, hi, v in zip(lo_row, hi_row, v_row, strict=True):
            inside += lo <= v <= hi
    return inside


#: The figures plugins/robodiag_fpde/README.md states, per scenario seed and bounds (3 decimals):
#: seed 7 is the table (strict: the `settle=0` precision), seed 11 the held-out line.
README_FIGURES = {
    7: {"kinematic": {"detection_precision": 1.0, "detection_recall": 0.902,
                      "isolation_accuracy": 1.0, "strict_precision": 0.973},
        "dynamic": {"detection_precision": 1.0, "detection_recall": 0.948,
                    "isolation_accuracy": 1.0, "strict_precision": 0.974}},
    11: {"kinematic": {"detection_precision": 1.0, "detection_recall": 0.906,
                       "isolation_accuracy": 0.999},
         "dynamic": {"detection_precision": 1.0, "detection_recall": 0.963,
                     "isolation_accuracy": 0.999}},
}


def test_bench_evaluation_on_seeded_twin_scenarios(tmp_path):
    """Scenario seed from FPDE_BENCH_SEED (default 7; held-out figures: 11)."""
    from robodiag_fpde.evaluation import score
    from robodiag_fpde.stages import detect_recording
    from test_fpde_stages import run

    start = time.perf_counter()
    seed = int(os.environ.get("FPDE_BENCH_SEED", "7"))
    reference, scenarios = simulate_scenarios(tmp_path, seed)
    took = time.perf_counter() - start
    results = {}
    for bounds in ("kinematic", "dynamic"):
        cfg = fpde_config(bounds)
        b = run("fpde.bounds", {"reference": reference}, cfg, tmp_path)["fpde_bounds"]
        out = run("fpde.evaluate", {"scenarios": scenarios, "fpde_bounds": b}, cfg, tmp_path)
        results[bounds] = out
        print(f"\n[{bounds} bounds] {out['text']}")
        kinds = scenarios.labels["kind"]
        print("  scenario kinds:", {k: int((kinds == k).sum()) for k in sorted(set(kinds))})
        for miss in out["fpde_evaluation"]["isolation_misses"][:8]:
            print("  miss:", miss, scenarios.labels["fault"][miss["cycle"]])
        # strict scoring: a report in the interval after a fault ends counts as a false detection
        det = detect_recording(scenarios, b, cfg, keep_values=False)
        strict = score(det["faults"], scenarios.truth, scenarios.truth_components, det["edges"],
                       settle=0)
        print(f"  strict (settle=0): precision {strict['detection_precision']:.3f}, isolation "
              f"accuracy {strict['isolation_accuracy']:.3f}, false alarms on healthy runs "
              f"{strict['false_alarm_intervals']} intervals")
        m = out["metrics"]
        assert strict["false_alarm_intervals"] == m["false_alarm_intervals"]
        assert strict["detection_precision"] <= m["detection_precision"]
        stated = README_FIGURES.get(seed, {}).get(bounds, {})
        found = {**m, "strict_precision": strict["detection_precision"]}
        for key, value in stated.items():  # what the FPDE README says of this seed
            assert round(found[key], 3) == value, (bounds, key, found[key], value)
    print(f"  ({scenarios.n_cycles} scenarios simulated in {took:.1f} s)")
    assert scenarios.n_cycles >= 200
    for out in results.values():
        m = out["metrics"]
        assert m["false_alarm_intervals"] == 0
        assert m["isolation_accuracy"] >= 0.95
