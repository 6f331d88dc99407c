"""Benchmark of the digital twin: simulated seconds per wall second, 30 delta cycles, one core.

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
        # the README's figure: >= 100x real time on one thread, even with the other core busy
        assert simulated / wall >= 100, f"{simulated / wall:.0f}x real time; the README: >= 100x"
