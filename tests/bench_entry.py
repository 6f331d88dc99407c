"""Start-up of the entry: `+stage=plugins` against the import floor, measured in one run.

The import floor is what any tracked command imports anyway (hydra, omegaconf, numpy and
mlflow.tracking, as tests/bench_core.py defines it). The plugin listing imports every plugin
and composes the config, but needs no MLflow: it stays within 0.8x the floor.

Run: python -m pytest tests/bench_entry.py -m benchmark -s
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

FLOOR = "import hydra, omegaconf, numpy, mlflow.tracking"


def _wall(args: list[str], cwd: Path) -> float:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    start = time.perf_counter()
    subprocess.run(args, cwd=cwd, env=env, check=True, capture_output=True, timeout=300)
    return time.perf_counter() - start


@pytest.mark.benchmark
def test_the_plugin_listing_costs_less_than_the_import_floor(tmp_path):
    py = sys.executable
    listing = [py, "-m", "robodiag", "+stage=plugins", f"hydra.run.dir={tmp_path / 'run'}"]
    _wall(listing, tmp_path)  # warm the file cache and the bytecode
    floors, listings = [], []
    for _ in range(5):  # interleaved: a change of load hits both alike
        floors.append(_wall([py, "-c", FLOOR], tmp_path))
        listings.append(_wall(listing, tmp_path))
    floor, plugins = min(floors), min(listings)
    print(f"\nload {os.getloadavg()[0]:.1f}; import floor best {floor:.2f} s; +stage=plugins "
          f"best {plugins:.2f} s ({plugins / floor:.2f}x the floor)")
    assert plugins <= 0.8 * floor, f"+stage=plugins {plugins:.2f} s > 0.8x the floor {floor:.2f} s"
