"""Study: false alarms of the default SPC detection on held-out normal cycles of the twin.

Run: python -m pytest tests/bench_spc_false_alarms.py -m benchmark -s
Seeds: SPC_SEEDS="21-30" (default, the README's held-out seeds) or e.g. "31-60". Each seed runs
what a user would (`+robot=delta_drv90l +stage=detect fault=none acquire.cycles=100
acquire.seed=S`, the default friction fault and 20 cycles of belt_looseness_j5 with the same
seed): its own 30 reference cycles and baseline, then 100 normal, 4 friction and 20 belt
cycles. About 30 s per seed on one core.
"""

from __future__ import annotations

import os

import pytest

import robodiag


def seeds() -> list[int]:
    text = os.environ.get("SPC_SEEDS", "21-30")
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


@pytest.mark.benchmark
@pytest.mark.slow
def test_held_out_normal_cycles_false_alarms(tmp_path) -> None:
    base = ["+robot=delta_drv90l", "+stage=detect", "tracking=none", "quiet=true"]
    lines, alarmed, beyond, cycles, belt_first = [], 0, 0, 0, []
    for seed in seeds():
        run = [*base, f"acquire.seed={seed}", f"hydra.run.dir={tmp_path / str(seed)}"]
        normal = robodiag.run([*run, "fault=none", "acquire.cycles=100"])
        friction = robodiag.run(run)
        belt = robodiag.run([*run, "fault=belt_looseness_j5", "acquire.cycles=20"])
        first_belt = belt["alarmed_cycles"][0] if belt["alarmed_cycles"] else None
        belt_first.append(first_belt)
        mpca = normal["mpca"]
        lines.append(
            f"  seed {seed:3d}: normal {normal['n_alarmed']:3d}/100 alarmed, "
            f"{mpca['beyond_cycles']:2d} beyond a limit "
            f"(SPE limit {mpca['spe_limit']:7.1f}, max {mpca['spe_max']:7.1f}, CUSUM max "
            f"{mpca['cusum_max']:4.1f}) | friction {friction['n_alarmed']}/4, joint "
            f"{friction['most_responsible_joint']} | belt {belt['n_alarmed']:2d}/20, first at "
            f"cycle {first_belt}")
        alarmed += normal["n_alarmed"]
        beyond += mpca["beyond_cycles"]
        cycles += normal["n_cycles"]
        assert friction["n_alarmed"] == 4 and friction["most_responsible_joint"] == 5
    print(f"\nSPC false alarms, default settings (judge {normal['judge']}, "
          f"{mpca['consecutive']} consecutive or {mpca['immediate_factor']}x a limit, "
          f"CUSUM h {mpca['cusum_h']}):")
    print("\n".join(lines))
    caught = [c for c in belt_first if c is not None]
    print(f"  total: {alarmed}/{cycles} normal cycles alarmed; {beyond} normal cycles beyond a "
          f"limit; belt alarmed in {len(caught)}/{len(belt_first)} runs of 20 cycles"
          + (f", first alarm at cycle {min(caught)}-{max(caught)}" if caught else ""))
    # the targets the README's "False alarms" table states for the default judge: no normal
    # cycle alarmed on any held-out seed, friction J5 caught 4/4 (asserted per seed above)
    assert alarmed == 0, f"{alarmed}/{cycles} normal cycles alarmed; the README states 0"
