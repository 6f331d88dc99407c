"""Study: the SPC judges side by side on the same twin recordings (README, "SPC detection").

Run: python -m pytest tests/bench_spc_judges.py -m benchmark -s
Seeds: SPC_JUDGE_SEEDS="101-110" (default) or any range. Per seed (a new robot unit): 30
reference cycles from minute 60 of operation, then 100 normal cycles right after them (drift),
4 friction_j5 and 4 belt_looseness_j5 cycles, simulated once; each judge runs the spc.baseline
and spc.detect stages on the same recordings. Judges: the default (`spc=paper_ewma`), the
paper's fixed centre (`spc=paper`), the batch-level multiway PCA with run rule and CUSUM
(`spc=default`, judge mpca) and the per-sample T²/SPE count (`spc.judge=t2_spe`).
"""

from __future__ import annotations

import os

import pytest
from omegaconf import OmegaConf

JUDGES = {
    "paper_ewma (default)": ["spc=paper_ewma"],
    "paper (fixed centre)": ["spc=paper"],
    "mpca + CUSUM": ["spc=default"],
    "t2_spe": ["spc=default", "spc.judge=t2_spe"],
}


def seeds() -> list[int]:
    text = os.environ.get("SPC_JUDGE_SEEDS", "101-110")
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def _stage(name, inputs, cfg, tmp_path):
    from robodiag import artifacts
    from robodiag.context import StageContext
    from robodiag.registry import get_stage

    out = get_stage(name).fn(inputs, cfg, StageContext(stage=name, plugin=name,
                                                       run_dir=tmp_path, quiet=True))
    if name == "spc.baseline":  # through the artifact store, as the runner passes it on
        path = artifacts.save(out["spc_baseline"], "spc_baseline", tmp_path, "spc_baseline")
        return artifacts.load(path, "spc_baseline")
    return out["summary"]


@pytest.mark.benchmark
@pytest.mark.slow
def test_judges_side_by_side(tmp_path) -> None:
    from robodiag_sim.acquire import build_twin, recordings_start, simulate_recording, start_minutes
    from robodiag_sim.faults import build_faults

    from robodiag.testing import compose

    base = ["+robot=delta_drv90l", "+stage=detect"]
    counts = {j: {"normal": 0, "friction": 0, "belt": 0} for j in JUDGES}
    n_normal = 0
    for seed in seeds():
        cfg = compose([*base, f"acquire.seed={seed}"])
        twin = build_twin(cfg.robot, cfg.task, seed)
        start = start_minutes(cfg.acquire)
        after = recordings_start(cfg.acquire, twin)
        ref = simulate_recording(twin, cfg.sensors, [], 30, seed, 0, start_min=start)
        recs = {}
        for key, fault, count in (("normal", "none", 100), ("friction", "friction_j5", 4),
                                  ("belt", "belt_looseness_j5", 4)):
            faults = build_faults(compose([*base, f"fault={fault}"]).fault, twin.robot)
            recs[key] = simulate_recording(twin, cfg.sensors, faults, count, seed, 1,
                                           start_min=after)
        n_normal += 100
        line = [f"  seed {seed}:"]
        for judge, overrides in JUDGES.items():
            jcfg = compose([*base, f"acquire.seed={seed}", *overrides])
            jcfg = OmegaConf.create(OmegaConf.to_container(jcfg, resolve=True))
            baseline = _stage("spc.baseline", {"reference": ref}, jcfg, tmp_path)
            for key, rec in recs.items():
                summary = _stage("spc.detect", {"recordings": rec, "spc_baseline": baseline},
                                 jcfg, tmp_path)
                counts[judge][key] += summary["n_alarmed"]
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
    # what the README states of the default: no normal cycle alarmed, every faulty one
    default = counts["paper_ewma (default)"]
    assert default == {"normal": 0, "friction": 4 * n_seeds, "belt": 4 * n_seeds}
