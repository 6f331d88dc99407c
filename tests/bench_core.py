"""Start-up benchmark: plugin listing and a warm detect against the import floor.

Run: python -m pytest tests/bench_core.py -m benchmark -s
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest


def wall(args: list[str], cwd: Path, repeat: int = 5) -> tuple[float, float]:
    """(best, median) wall seconds of a command."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(args, cwd=cwd, env=env, check=True, capture_output=True, timeout=300)
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times)


@pytest.mark.benchmark
def test_startup_figures(tmp_path):
    py = sys.executable
    store = [f"tracking.path={tmp_path / 'mlflow.db'}", f"tracking.artifacts={tmp_path / 'art'}"]
    detect = [py, "-m", "robodiag", "+robot=beagle2", "+stage=detect", *store]
    subprocess.run(detect, cwd=tmp_path, check=True, capture_output=True, timeout=600)  # cold
    floor = wall([py, "-c", "import hydra, omegaconf, numpy, mlflow.tracking"], tmp_path)
    listing = wall([py, "-m", "robodiag", "+stage=plugins"], tmp_path)
    warm = wall(detect, tmp_path)
    print()
    print(f"import floor (hydra, omegaconf, numpy, mlflow) best {floor[0]:.2f} s, "
          f"median {floor[1]:.2f} s")
    print(f"+stage=plugins                      best {listing[0]:.2f} s, median {listing[1]:.2f} s "
          f"({listing[0] / floor[0]:.2f}x the import floor)")
    print(f"warm +robot=beagle2 +stage=detect   best {warm[0]:.2f} s, median {warm[1]:.2f} s "
          f"({warm[0] / floor[0]:.1f}x the import floor)")
    # docs/benchmarks.md: against the import floor measured in the same run, the plugin listing
    # (which composes the config twice, both in robodiag's gate) within 1.5x, a warm detect
    # whose stage results are reused within 4x; the absolute times are printed only
    assert listing[0] < 1.5 * floor[0], (
        f"+stage=plugins {listing[0]:.2f} s >= 1.5x the floor {floor[0]:.2f} s")
    assert warm[0] < 4 * floor[0], f"warm detect {warm[0]:.2f} s > 4x the floor {floor[0]:.2f} s"
