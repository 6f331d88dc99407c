"""Benchmark of fleet diagnosis: the fleet's simulation rate and the default train / evaluate.

    python -m pytest tests/bench_diagnosis.py -m benchmark -s

Prints the simulation rate (diagnostic operations per second) of one unit in one process
(the reference, measured in the same run) and of the default fleet in its processes, and the
wall times of the default ``+stage=train`` (fleet simulation + fit + registering) and
``+stage=evaluate`` (the same fleet reused, held-out-unit groups fitted). Asserted: the fleet's
processes simulate no slower than 0.8 x the one-process reference, and fitting takes less time
than simulating (the fleet, not the model, is the cost to size).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.benchmark


def _cli(args: list[str], tmp: Path, name: str) -> tuple[float, dict]:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    cmd = [sys.executable, "-m", "robodiag", "+robot=delta_drv90l", *args,
           f"hydra.run.dir={tmp / name}", "quiet=true", f"tracking.path={tmp / 'mlflow.db'}",
           f"tracking.artifacts={tmp / 'mlartifacts'}"]
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    took = time.perf_counter() - start
    assert done.returncode == 0, done.stderr[-2000:]
    return took, json.loads((tmp / name / "summary.json").read_text())


def _one_unit_rate(tmp: Path) -> float:
    """Operations per second of one default unit simulated in this process."""
    from robodiag.testing import compose, run_stage

    cfg = compose(["+robot=delta_drv90l", "fleet.units=1", "fleet.workers=1",
                   "fleet.first_seed=9000"])
    start = time.perf_counter()
    rec = run_stage("sim.acquire_fleet", {}, cfg, tmp / "one")["fleet_operations"]
    return rec.n_cycles / (time.perf_counter() - start)


def test_fleet_rate_and_default_train_and_evaluate_wall_times(tmp_path: Path) -> None:
    reference = _one_unit_rate(tmp_path)
    train_wall, train = _cli(["+stage=train"], tmp_path, "train")
    evaluate_wall, evaluate = _cli(["+stage=evaluate"], tmp_path, "evaluate")
    sim = train["stages"]["acquire_fleet"]
    ops = sim["summary"]["operations"]
    rate = ops / sim["seconds"]
    fit = train["stages"]["train"]["seconds"]
    assert evaluate["stages"]["acquire_fleet"]["reused"] is True
    print(f"\nfleet simulation: {ops} operations of {sim['summary']['units']} units in "
          f"{sim['seconds']:.0f} s: {rate:.1f} operations/s ({reference:.1f} operations/s for "
          f"one unit in one process, {rate / reference:.2f}x); default +stage=train "
          f"{train_wall:.0f} s wall (simulation {sim['seconds']:.0f} s, fit + calibration + "
          f"registering {fit:.0f} s); default +stage=evaluate {evaluate_wall:.0f} s wall "
          f"(fleet reused; {evaluate['heldout_units']} held-out units, accuracy "
          f"{evaluate['accuracy']:.4f}, ECE {evaluate['ece']:.4f}); {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}")
    assert rate >= 0.8 * reference
    assert fit < sim["seconds"]
