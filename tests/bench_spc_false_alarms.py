"""Study: false alarms of the default SPC judge on held-out normal cycles of the twin.

Run: python -m pytest tests/bench_spc_false_alarms.py -m benchmark -s
Seeds: SPC_SEEDS="101-120" (default, the held-out seeds) or any range. Each seed is a
new robot (its own manufacturing draw) and runs what a user would (`+robot=delta_drv90l
+stage=detect fault=none acquire.cycles=100 acquire.seed=S`, then the default friction fault
and 4 cycles of belt_looseness_j5 with the same seed): its own 30 reference cycles from minute
60 of operation and its own baseline, then 100 normal cycles right after them (24 minutes, while
the friction still falls with the gearbox warm-up), 4 friction and 4 belt cycles. About 40 s
per seed on one core.
"""

from __future__ import annotations

import os

import pytest

import robodiag


def seed_range(variable: str, default: str) -> list[int]:
    """The seeds `first-last` (or one) the environment variable names, else `default`'s."""
    first, _, last = os.environ.get(variable, default).partition("-")
    return list(range(int(first), int(last or first) + 1))


def seeds() -> list[int]:
    return seed_range("SPC_SEEDS", "101-120")


@pytest.mark.benchmark
@pytest.mark.slow
def test_held_out_normal_cycles_false_alarms(tmp_path) -> None:
    from robodiag_spc.rules import NelsonRules

    base = ["+robot=delta_drv90l", "+stage=detect", "tracking=none", "quiet=true"]

    # the default judge's rules keep the rule set's thresholds (spc=paper sets none)
    thresholds = {f"rule{n}": t for n, t in NelsonRules.default_thresholds.items()}
    lines, alarmed, cycles, margins = [], 0, 0, []
    caught = {"friction": 0, "belt": 0}
    for seed in seeds():
        run = [*base, f"acquire.seed={seed}", f"hydra.run.dir={tmp_path / str(seed)}"]
        normal = robodiag.run([*run, "fault=none", "acquire.cycles=100"])
        friction = robodiag.run(run)
        belt = robodiag.run([*run, "fault=belt_looseness_j5"])
        worst = normal["rule_counts_max"]
        margins.append(max(worst[r] / t for r, t in thresholds.items()))
        lines.append(
            f"  seed {seed:3d}: normal {normal['n_alarmed']:3d}/100 alarmed, Xbar>3s mean "
            f"{normal['xbar_beyond_mean']:5.1f}, worst cycle R1 {worst['rule1']:3d} R5 "
            f"{worst['rule5']:3d} R6 {worst['rule6']:3d} R8 {worst['rule8']:3d} | friction "
            f"{friction['n_alarmed']}/4 joint {friction['most_responsible_joint']} | belt "
            f"{belt['n_alarmed']}/4 joint {belt['most_responsible_joint']}")
        alarmed += normal["n_alarmed"]
        cycles += normal["n_cycles"]
        caught["friction"] += friction["n_alarmed"] == 4
        caught["belt"] += belt["n_alarmed"] == 4
    print(f"\nSPC false alarms, default judge ({normal['judge']}, centre EWMA "
          f"{normal['center_ewma']}, thresholds "
          + " / ".join(f"R{r[4:]} {t}" for r, t in thresholds.items()) + "):")
    print("\n".join(lines))
    print(f"  total: {alarmed}/{cycles} normal cycles alarmed; worst normal cycle at "
          f"{max(margins):.2f} of a threshold; friction 4/4 on {caught['friction']}/"
          f"{len(margins)} seeds, belt 4/4 on {caught['belt']}/{len(margins)}")
    # docs/results.md: 0 normal cycles alarmed, friction and looseness 4/4 on every seed
    assert alarmed == 0, f"{alarmed}/{cycles} normal cycles alarmed; docs/results.md states 0"
    assert caught["friction"] == len(margins) and caught["belt"] == len(margins)
