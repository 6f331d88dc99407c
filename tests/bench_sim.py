"""Benchmark of the digital twin: 30 delta cycles on one core, against raw MuJoCo.

The reference, measured in the same run: ``mujoco.rollout`` of the twin's own model over the
same precomputed controls and number of steps, without the twin's work around it (models per
segment, controls, sensor interpolation). The ratio is asserted; real-time factors are printed.

Run: pytest tests/bench_sim.py -m benchmark -s
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from omegaconf import OmegaConf

from robodiag.testing import config_file


@pytest.mark.benchmark
def test_bench_delta_30_cycles() -> None:
    from robodiag_sim.acquire import build_twin, cycle_rngs
    from robodiag_sim.faults import build_faults

    robot = OmegaConf.load(config_file("robot", "delta_drv90l")).robot
    task = OmegaConf.load(config_file("task", "delta_pick_place"))
    twin = build_twin(robot, task)
    for label, fault in (("healthy", "none"), ("belt_looseness_j5", "belt_looseness_j5")):
        faults = build_faults(OmegaConf.load(config_file("fault", fault)), twin.robot)
        rngs, _ = cycle_rngs(0, 0, 30)
        twin.run(faults, rngs[:1], start_min=0.0)  # warm-up: imports, first model compile
        walls = []
        for _ in range(3):  # other processes share the cores: report the best and the median
            start = time.perf_counter()
            signals = twin.run(faults, rngs, start_min=0.0)
            walls.append(time.perf_counter() - start)
            assert np.isfinite(signals.tau).all()
        wall, median = min(walls), float(np.median(walls))
        simulated = 30 * twin.samples * twin.sample_time
        load = os.getloadavg()[0]
        print(
            f"\n[bench] delta_drv90l {label}: 30 cycles x {twin.samples * twin.sample_time:.3f} s "
            f"simulated in {wall:.2f} s wall -> {simulated / wall:.0f}x real time "
            f"(median of 3 passes {simulated / median:.0f}x) "
            f"({twin.steps * 30 / wall / 1000:.0f}k physics steps/s, "
            f"step {twin.timestep * 1000:g} ms, "
            f"1 thread, load average {load:.1f})"
        )
        raw = raw_mujoco_seconds(twin, rngs[0], 30)
        print(f"[bench] raw mujoco.rollout, same model and controls: {simulated / raw:.0f}x real "
              f"time; the twin runs at {raw / wall:.2f} of it")
        # the twin's work around the physics costs at most a third of raw MuJoCo's speed
        assert wall <= 1.5 * raw, f"twin {wall:.2f} s > 1.5x raw MuJoCo's {raw:.2f} s"


def raw_mujoco_seconds(twin, rng, cycles: int) -> float:
    """Best of 3 wall seconds of `cycles` raw ``mujoco.rollout`` calls of the twin's healthy
    model over its own controls (the same physics steps as `cycles` twin cycles)."""
    import mujoco
    from mujoco import rollout

    (_, _, params), = list(twin.segments([]))
    m = twin.model(twin.gains, twin.friction_factors(0.0), params, 0.0)
    d = mujoco.MjData(m)
    state = twin.initial_state(m, d, params)
    ctrl = twin.controls([], twin.gains, rng)[None]
    rollout.rollout(m, d, state[None], ctrl)  # warm-up
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(cycles):
            rollout.rollout(m, d, state[None], ctrl)
        best = min(best, time.perf_counter() - start)
    return best


@pytest.mark.benchmark
def test_bench_acquire_tracking_cost(tmp_path) -> None:
    """``+robot=delta_drv90l +stage=acquire`` through the CLI on a new store, against the same
    command with ``tracking=none`` (same run; best of 2 each): logging the stage's artifacts
    costs no more than writing them once."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env["ROBODIAG_CACHE"] = str(tmp_path / "cache")
    base = [sys.executable, "-m", "robodiag", "+robot=delta_drv90l", "+stage=acquire",
            "quiet=true"]

    def wall(args: list[str]) -> float:
        start = time.perf_counter()
        subprocess.run(args, cwd=tmp_path, env=env, check=True, capture_output=True,
                       timeout=900)
        return time.perf_counter() - start

    # the store template is built once per MLflow version, as on a user's machine
    from robodiag.store_template import ensure_template

    os.environ["ROBODIAG_CACHE"] = env["ROBODIAG_CACHE"]
    try:
        ensure_template()
    finally:
        os.environ.pop("ROBODIAG_CACHE")
    untracked, tracked = [], []
    for n in range(2):
        untracked.append(wall([*base, "tracking=none", f"hydra.run.dir={tmp_path / f'n{n}'}"]))
        store = tmp_path / f"store{n}"
        tracked.append(wall([*base, f"tracking.path={store / 'mlflow.db'}",
                             f"tracking.artifacts={store / 'art'}",
                             f"hydra.run.dir={tmp_path / f't{n}'}"]))
    none, new_store = min(untracked), min(tracked)
    print(f"\n[bench] delta_drv90l acquire, tracking=none {none:.2f} s; on a new store "
          f"{new_store:.2f} s ({new_store / none:.2f}x; load average "
          f"{os.getloadavg()[0]:.1f})")
    assert new_store <= 1.3 * none, (
        f"tracked acquire {new_store:.2f} s > 1.3x its tracking=none run {none:.2f} s")
