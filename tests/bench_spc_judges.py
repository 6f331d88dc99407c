"""Study: the SPC judges side by side on the same twin recordings (README, "SPC detection").

Run: python -m pytest tests/bench_spc_judges.py -m benchmark -s
Seeds: SPC_JUDGE_SEEDS="101-110" (default) or any range. Per seed (a new robot unit): 30
reference cycles from minute 60 of operation, then 100 normal cycles right after them (drift),
4 friction_j5 and 4 belt_looseness_j5 cycles, simulated once; one spc.baseline per seed (the
judges differ in `spc` alone, which it does not read) and each judge's spc.detect on the same
recordings. Judges: the default (`spc=paper_ewma`), the
paper's fixed centre (`spc=paper`), the batch-level multiway PCA with run rule and CUSUM
(`spc=default`, judge mpca) and the per-sample T²/SPE count (`spc.judge=t2_spe`).
"""

from __future__ import annotations

import pytest
from bench_spc_false_alarms import seed_range
from omegaconf import OmegaConf

JUDGES = {
    "paper_ewma (default)": ["spc=paper_ewma"],
    "paper (fixed centre)": ["spc=paper"],
    "mpca + CUSUM": ["spc=default"],
    "t2_spe": ["spc=default", "spc.judge=t2_spe"],
}


def seeds() -> list[int]:
    return seed_range("SPC_JUDGE_SEEDS", "101-110")


@pytest.mark.benchmark
@pytest.mark.slow
def test_judges_side_by_side(tmp_path) -> None:
    from robodiag_sim.acquire import (
        STREAMS,
        build_twin,
        recordings_start,
        simulate_recording,
        start_minutes,
    )
    from robodiag_sim.faults import build_faults
    from spc_support import run_baseline, run_detect

    from robodiag.testing import compose

    base = ["+robot=delta_drv90l", "+stage=detect"]
    counts = {j: {"normal": 0, "friction": 0, "belt": 0} for j in JUDGES}
    # the judges' configs differ in `spc` alone, which spc.baseline does not read: one baseline
    # per seed serves them all (the runner would reuse it likewise)
    judges = {judge: OmegaConf.create(OmegaConf.to_container(compose([*base, *overrides]),
                                                             resolve=True))
              for judge, overrides in JUDGES.items()}
    faults_cfg = {key: compose([*base, f"fault={fault}"]).fault
                  for key, fault in (("friction", "friction_j5"), ("belt", "belt_looseness_j5"))}
    n_normal = 0
    for seed in seeds():
        cfg = compose([*base, f"acquire.seed={seed}"])
        twin = build_twin(cfg.robot, cfg.task, seed)
        ref = simulate_recording(twin, cfg.sensors, [], cfg.acquire.reference_cycles, seed,
                                 STREAMS["reference"], start_min=start_minutes(cfg.acquire))
        after = recordings_start(cfg.acquire, twin)
        recs = {"normal": simulate_recording(twin, cfg.sensors, [], 100, seed,
                                             STREAMS["recordings"], start_min=after)}
        for key, fault_cfg in faults_cfg.items():
            recs[key] = simulate_recording(twin, cfg.sensors, build_faults(fault_cfg, twin.robot),
                                           4, seed, STREAMS["recordings"], start_min=after)
        n_normal += 100
        baseline = run_baseline(ref, next(iter(judges.values())), tmp_path)
        line = [f"  seed {seed}:"]
        for judge, jcfg in judges.items():
            for key, rec in recs.items():
                counts[judge][key] += run_detect(rec, baseline, jcfg, tmp_path)["summary"][
                    "n_alarmed"]
            line.append(f"{judge.split()[0]} {counts[judge]['normal']}")
        print(" ".join(line), flush=True)
    n_seeds = len(seeds())
    print(f"\nSPC judges on the same recordings, seeds {seeds()[0]}-{seeds()[-1]} "
          f"({n_seeds} robots):")
    print("| judge | normal cycles alarmed | friction J5 cycles alarmed | belt J5 cycles alarmed |")
    print("|---|---|---|---|")
    for judge, c in counts.items():
        print(f"| {judge} | {c['normal']} / {n_normal} | {c['friction']} / {4 * n_seeds} | "
              f"{c['belt']} / {4 * n_seeds} |")
    # what docs/results.md states of the default: no normal cycle alarmed, every faulty one
    default = counts["paper_ewma (default)"]
    assert default == {"normal": 0, "friction": 4 * n_seeds, "belt": 4 * n_seeds}
