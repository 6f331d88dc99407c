"""Benchmark of the sim stages' memory estimate (robodiag_sim.budget) against the real peak.

Run: pytest tests/bench_sim_memory.py -m benchmark -s

Two acquisitions of beagle2 in fresh interpreters, 1 and 101 fault cycles (1 reference
cycle): the growth of the peak resident memory per added cycle is what the estimate must
cover. Target: the estimate is not below the measurement (it guards memory) and at most twice
it (it must not refuse runs that fit).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

PEAK = ("import resource, sys; from robodiag.cli import main; code = main(sys.argv[1:]); "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(code)")


def _peak_bytes(cycles: int, run_dir: Path) -> int:
    args = ["+robot=beagle2", "+stage=acquire", "tracking=none", "quiet=true", "force=true",
            f"acquire.cycles={cycles}", "acquire.reference_cycles=1", f"hydra.run.dir={run_dir}"]
    proc = subprocess.run([sys.executable, "-c", PEAK, *args], capture_output=True, text=True,
                          timeout=600, check=True)
    return int(proc.stdout.strip().splitlines()[-1]) * 1024  # ru_maxrss is in KiB on Linux


@pytest.mark.benchmark
def test_bench_memory_estimate_covers_the_measured_peak(tmp_path: Path) -> None:
    from hydra import compose, initialize_config_dir
    from robodiag_sim.budget import simulation_bytes

    from robodiag.paths import conf_dir
    from robodiag.robot import load_robot
    from robodiag.schema import register_configs

    register_configs()
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        cfg = compose("config", ["+robot=beagle2"])
    robot = load_robot(cfg.robot)
    estimate = [simulation_bytes(robot, cfg.task, cfg.sensors, c + 1, 0.0005)[0] for c in (1, 101)]
    measured = [_peak_bytes(c, tmp_path / f"run{c}") for c in (1, 101)]
    per_cycle_estimate = (estimate[1] - estimate[0]) / 100
    per_cycle_measured = (measured[1] - measured[0]) / 100
    print(f"\nbeagle2 acquire, memory per added cycle: estimated {per_cycle_estimate / 2**20:.2f} "
          f"MiB, measured {per_cycle_measured / 2**20:.2f} MiB (peak RSS, 1 vs 101 cycles); "
          "target: measured <= estimated <= 2 x measured")
    assert per_cycle_measured <= per_cycle_estimate <= 2 * per_cycle_measured
