"""RHI on the twin over fault sizes and robot units: never higher for a bigger fault, one
level per fault size across units.

Units 10-19 (``acquire.seed``) were not used to choose the default sets and floor (units 0-9
were; docs/health.md). Per unit: 30 original evaluation operations, then 10 current ones per
fault size, all through the stages health.baseline and health.evaluate with the defaults.

    python -m pytest -m slow tests/test_health_fault_sizes.py   # 1,400 operations, minutes
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
import robodiag_health.plugin  # noqa: F401
import robodiag_sim.plugin  # noqa: F401

from robodiag.testing import compose, run_stage

pytestmark = pytest.mark.slow

UNITS = range(10, 20)
MONOTONE_UNITS = UNITS[:3]
#: joint-5 friction: Coulomb + viscous x (1 + severity); the default fault is severity 2
FRICTION = (0.25, 0.5, 1.0, 2.0, 4.0)
#: share of the joint-5 belt pretension lost; the default fault loses 95 % (severity 19) with a
#: +-2 mrad dead band, which scales here with the share lost
BELT = (0.1, 0.3, 0.5, 0.7, 0.95)


def fault(kind: str, size: float) -> dict:
    if kind == "friction":
        return {"name": "friction", "joint": 5, "severity": size}
    return {"name": "belt_looseness", "joint": 5, "severity": size / (1.0 - size),
            "backlash": 0.002 * size / 0.95}


def unit_rhi(unit: int) -> dict[tuple[str, float], tuple[float, str]]:
    """RHI and level of every fault size on one unit (one baseline, shared originals)."""
    from robodiag_sim.acquire import STREAMS, simulate_recording, sweep_twin
    from robodiag_sim.faults import build_faults

    cfg = compose(["+robot=delta_drv90l", f"acquire.seed={unit}"])
    twin, meta = sweep_twin(cfg, None)
    start = float(cfg.acquire.evaluation.start_min)

    def operations(faults: list, count: int, stream: str):
        return simulate_recording(twin, cfg.sensors, faults, count, unit, STREAMS[stream],
                                  None, stream, meta, start)

    original = operations([], 30, "eval_original")
    base = run_stage("health.baseline", {"eval_original": original}, cfg)["health_baseline"]
    out = {}
    for kind, sizes in (("none", (0.0,)), ("friction", FRICTION), ("belt", BELT)):
        for size in sizes:
            faults = [] if kind == "none" else build_faults({"faults": [fault(kind, size)]},
                                                            twin.robot)
            current = operations(faults, 10, "eval_current")
            summary = run_stage("health.evaluate", {"eval_current": current,
                                                    "health_baseline": base}, cfg)["summary"]
            out[kind, size] = (summary["rhi"], summary["rhi_level"])
    return out


@pytest.fixture(scope="module")
def fleet():
    return {unit: unit_rhi(unit) for unit in UNITS}


@pytest.mark.parametrize("kind, sizes", [("friction", FRICTION), ("belt", BELT)])
def test_rhi_never_rises_with_fault_size(fleet, kind, sizes):
    for unit in MONOTONE_UNITS:
        rhi = [fleet[unit]["none", 0.0][0]] + [fleet[unit][kind, s][0] for s in sizes]
        assert (np.diff(rhi) <= 1e-12).all(), (unit, rhi)
        assert rhi[0] - rhi[-1] > 0.4, (unit, rhi)  # and it does fall


def test_one_fault_size_gets_one_level_on_nine_of_ten_units(fleet):
    conditions = [("none", 0.0)] + [("friction", s) for s in FRICTION] + [
        ("belt", s) for s in BELT]
    for condition in conditions:
        levels = Counter(fleet[unit][condition][1] for unit in UNITS)
        assert levels.most_common(1)[0][1] >= 9, (condition, levels)
    # the defaults: healthy good, friction x3 severe, the loose belt medium (paper 001 Table 8)
    for condition, level in ((("none", 0.0), "good"), (("friction", 2.0), "severe_aging"),
                             (("belt", 0.95), "medium_aging")):
        assert Counter(fleet[u][condition][1] for u in UNITS).most_common(1)[0][0] == level
