"""Study of the batch-chart decision rules (the MPCA judge, its run rule and CUSUM) on the twin.

Run: python -m pytest tests/bench_spc_limits.py -m benchmark -s      (about 6 min, one core)
Development seeds 0-20 (SPC_SEEDS to change): per seed its own 30 reference cycles (stream 0)
and 100 normal cycles (stream 1), as `+stage=detect fault=none acquire.cycles=100
acquire.seed=S` draws them; plus 5 x 20 friction_j5 and 5 x 20 belt_looseness_j5 cycles
(seeds 0-4, stream 1) judged against every seed's baseline. Prints the single-cycle limits
compared, the run rule, and the capped / uncapped CUSUM variants of the batch SPE.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from bench_spc_false_alarms import seeds

FAULT_SEEDS = range(5)
FAULT_CYCLES = 20


def simulate(fault: str, seed: int, cycles: int, stream: int):
    from hydra import compose, initialize_config_dir
    from robodiag_sim.acquire import build_twin, recordings_start, simulate_recording, start_minutes
    from robodiag_sim.faults import build_faults

    from robodiag.paths import conf_dir
    from robodiag.schema import register_configs

    register_configs()
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["+robot=delta_drv90l", "+stage=detect",
                                           f"fault={fault}"])
    twin = build_twin(cfg.robot, cfg.task, seed)  # each seed its own robot unit, as acquire
    start = start_minutes(cfg.acquire) if stream == 0 else recordings_start(cfg.acquire, twin)
    return simulate_recording(twin, cfg.sensors, build_faults(cfg.fault, twin.robot), cycles,
                              seed, stream, start_min=start)


def single_cycle_limits(loo: np.ndarray) -> dict[str, float]:
    """Candidate SPE limits from the leave-one-out reference SPE, each at 99.9 and 99.99 %."""
    from robodiag_spc.charts import box_limit
    from scipy import stats

    n, mean, var = loo.size, loo.mean(), loo.var(ddof=1)
    upper_var = var * (n - 1) / stats.chi2.ppf(0.05, n - 1)  # 95 % upper bound of the variance
    skew = max(float(stats.skew(loo, bias=False)), 1e-3)
    h = 8.0 / skew**2  # shifted g·χ²_h with the sample's mean, variance and skewness
    g = np.sqrt(var) / np.sqrt(2.0 * h)
    logs = np.log(loo)
    out = {}
    for alpha in (0.999, 0.9999):
        out[f"Box {alpha}"] = box_limit(mean, var, alpha)
        out[f"Box, upper variance, {alpha}"] = box_limit(mean, upper_var, alpha)
        out[f"three-moment chi2 {alpha}"] = mean - g * h + g * stats.chi2.ppf(alpha, h)
        out[f"log-normal {alpha}"] = float(np.exp(
            logs.mean() + stats.t.ppf(alpha, n - 1) * logs.std(ddof=1) * np.sqrt(1 + 1 / n)))
    return out


@pytest.mark.benchmark
@pytest.mark.slow
def test_batch_chart_decision_rules_on_development_seeds() -> None:
    from robodiag_spc.detection import batch_alarms, cusum
    from robodiag_spc.mpca import MpcaChart, f_limit
    from robodiag_spc.preprocess import SpcChannels

    os.environ.setdefault("SPC_SEEDS", "0-20")
    friction = [simulate("friction_j5", s, FAULT_CYCLES, 1) for s in FAULT_SEEDS]
    belt = [simulate("belt_looseness_j5", s, FAULT_CYCLES, 1) for s in FAULT_SEEDS]
    single: dict[str, list[np.ndarray]] = {}
    rule: dict[float, list[np.ndarray]] = {}
    z_scores: dict[str, list[np.ndarray]] = {"none": [], "friction": [], "belt": []}
    ratios, fitted_h = [], []
    for seed in seeds():
        ref = simulate("none", seed, 30, 0)
        pre = SpcChannels().fit(ref)
        z_ref = pre.transform(ref)
        groups = {"none": [pre.transform(simulate("none", seed, 100, 1))],
                  "friction": [pre.transform(r) for r in friction],
                  "belt": [pre.transform(r) for r in belt]}
        for share in (0.5, 0.7, 0.9):
            chart = MpcaChart(explained_variance=share).fit(z_ref)
            loo = chart.loo_spe_[:, chart.n_components_ - 1]
            for name, zs in groups.items():
                for z in zs:
                    t2, spe = chart.statistics(z)
                    alarmed = np.zeros(len(spe), dtype=bool)
                    alarmed[[a["cycle"] for a in batch_alarms(
                        t2, spe, chart.t2_limit_, chart.spe_limit_, z.shape[1], 2, 3.0)]] = True
                    rule.setdefault(share, []).append((name, alarmed))
                    if share != 0.9:
                        continue
                    for label, limit in single_cycle_limits(loo).items():
                        alpha = 0.9999 if label.endswith("0.9999") else 0.999
                        t2_limit = f_limit(chart.n_components_, chart.n_reference_, alpha)
                        single.setdefault(label, []).append(
                            (name, (spe > limit) | (t2 > t2_limit)))
                    z_scores[name].append(chart.spe_scores(spe))
                    fitted_h.append(2.0 * loo.mean() ** 2 / loo.var(ddof=1))
                    if name == "none":
                        ratios.append(np.maximum(t2 / chart.t2_limit_, spe / chart.spe_limit_))

    def summary(entries: list[tuple[str, np.ndarray]]) -> str:
        normal = [a for n, a in entries if n == "none"]
        rate = {n: np.mean(np.concatenate([a for m, a in entries if m == n]))
                for n in ("friction", "belt")}
        return (f"normal {sum(int(a.sum()) for a in normal):3d}/{100 * len(normal)} "
                f"(seeds with any {sum(bool(a.any()) for a in normal):2d}) | friction "
                f"{100 * rate['friction']:5.1f} % | belt {100 * rate['belt']:5.1f} %")

    from scipy import stats

    normal_ratio = np.concatenate(ratios)
    mean_h = float(np.mean(fitted_h))
    print(f"\nBatch chart decision rules, seeds {os.environ['SPC_SEEDS']} (90 % components "
          "unless stated)")
    for label, entries in single.items():
        print(f"  single cycle, {label:30s}: {summary(entries)}")
    for share, entries in rule.items():
        print(f"  run rule (2 in a row or 3x), {share:.0%} components: {summary(entries)}")
    print(f"  normal cycles: largest ratio to a limit {normal_ratio.max():.2f}, skewness of "
          f"that ratio {stats.skew(normal_ratio):.2f} (a chi2 with the fitted h: "
          f"{np.sqrt(8.0 / mean_h):.2f})")

    zs = {n: np.concatenate(v) for n, v in z_scores.items()}
    print(f"  log-SPE scores: normal {zs['none'].mean():.2f} +- {zs['none'].std():.2f} "
          f"(max {zs['none'].max():.2f}), belt {zs['belt'].mean():.2f} +- "
          f"{zs['belt'].std():.2f}")
    normal_runs, belt_runs = z_scores["none"], z_scores["belt"]
    for k, cap, h in ((1.0, np.inf, 4.0), (1.0, np.inf, 8.0), (1.5, np.inf, 8.0),
                      (2.0, np.inf, 8.0), (1.0, 3.0, 8.0), (1.0, 3.0, 6.0)):
        normal_max = max(float(cusum(z, k, cap).max(initial=0.0)) for z in normal_runs)
        firsts = [int(np.argmax(s > h)) for s in (cusum(z, k, cap) for z in belt_runs)
                  if (s > h).any()]
        print(f"  CUSUM k {k}, cap {cap}, h {h}: normal runs alarmed "
              f"{sum(bool((cusum(z, k, cap) > h).any()) for z in normal_runs)}/"
              f"{len(normal_runs)} (max S {normal_max:.2f}) | belt runs alarmed "
              f"{len(firsts)}/{len(belt_runs)}, first alarm median "
              f"{np.median(firsts) if firsts else None} max {max(firsts) if firsts else None}")
    assert all(a.all() for n, a in rule[0.9] if n == "friction")
