"""Benchmark: vectorised RHI evaluate vs scikit-fuzzy ControlSystemSimulation, per point.

Run: python -m pytest tests/bench_health_fuzzy.py -m benchmark -s
Both evaluate the same default rule base (conf/fuzzy/rhi_mamdani.yaml) on the same random
(RAEI, RTI) points in one run; scikit-fuzzy computes one point per `compute()` call, as an
application would use it. Prints time per point, the speed-up and the largest difference.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import robodiag_health.plugin  # noqa: F401
from omegaconf import OmegaConf

from robodiag.registry import create_from_config
from robodiag.testing import config_file

POINTS = 10_000  # skfuzzy computes all of them too (~75 s)
REPEATS = 5


@pytest.mark.benchmark
def test_rhi_vectorised_vs_skfuzzy() -> None:
    from threadpoolctl import threadpool_limits

    rhi = create_from_config("fuzzy", OmegaConf.load(config_file("fuzzy", "rhi_mamdani")))
    rhi.fit()
    rng = np.random.default_rng(0)
    raei, rti = rng.random(POINTS), rng.random(POINTS)
    with threadpool_limits(1):
        rhi.evaluate(raei[:100], rti[:100])  # warm-up
        fast = float("inf")
        for _ in range(REPEATS):
            start = time.perf_counter()
            values = rhi.evaluate(raei, rti)
            fast = min(fast, time.perf_counter() - start)
        rhi.reference_evaluate(raei[:10], rti[:10])  # builds the ControlSystem, warm-up
        start = time.perf_counter()
        reference = rhi.reference_evaluate(raei, rti)
        slow = time.perf_counter() - start
    per_fast = fast / POINTS
    per_slow = slow / POINTS
    diff = float(np.abs(values - reference).max())
    print(
        f"\nRHI on {POINTS} points: vectorised {fast * 1e3:.1f} ms ({per_fast * 1e6:.2f} us/point);"
        f" skfuzzy ControlSystemSimulation {per_slow * 1e3:.2f} ms/point on the same points; "
        f"speed-up {per_slow / per_fast:.0f}x; max |difference| {diff:.2e}"
    )
    assert diff <= 1e-3
    assert per_slow / per_fast >= 100
