"""Benchmark: SPC detection throughput on one core, vectorised vs a per-point loop of the rules.

Run: python -m pytest tests/bench_spc.py -m benchmark -s
The stage and core paths are measured against one read of the same 19 float64 channels from
memory (CPU time of one thread, so that other processes on the machine count less; the three
timed in turn, round after round), the rules against a per-point loop.
End to end = preprocessing (19 channels) + PCA projection + Xbar-R groups and limits + all 8
Nelson rules + per-rule counts, over many 2411-sample cycles, through the functions the
``spc.detect`` stage calls (`detection.scan`: the channels a few cycles at a time, then
`detection.monitor`). The loop is
`loop_nelson` from tests/test_spc_rules.py (the oracle of the equivalence test), run in the
same command.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import robodiag_spc.plugin  # noqa: F401
from robodiag_spc.detection import monitor, scan
from robodiag_spc.model import fit_model
from robodiag_spc.rules import NelsonRules
from spc_support import loop_nelson
from timed_rounds import in_turn

from robodiag.testing import synthetic_recording as make_recording

CYCLES = 160
LOOP_CYCLES = 3
REPEATS = 5


def best_time(fn, repeats: int = REPEATS, clock=time.perf_counter) -> float:
    """Best of `repeats` timings of `fn` by `clock`, after one untimed warm-up call."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        start = clock()
        fn()
        best = min(best, clock() - start)
    return best


@pytest.mark.benchmark
def test_spc_throughput_vs_loop() -> None:
    from threadpoolctl import threadpool_limits

    configs = {"preprocess": {"name": "spc_channels"}, "projection": {"name": "pca"},
               "chart": {"name": "xbar_r", "n": 5}}
    model = fit_model(make_recording(30, seed=1), configs, "delta_drv90l")
    rec = make_recording(CYCLES, "friction", severity=0.5, seed=2)
    rules = NelsonRules()
    chart = model.chart
    centre, sigma = chart.center_.T, chart.sigma_.T
    samples = rec.n_cycles * rec.n_samples

    def end_to_end():
        mon = monitor(model, scan(model, rec, charts=False).y, rules)
        return rules.counts(mon.flags)

    with threadpool_limits(1):
        t_stage = best_time(end_to_end)
        t_pre = best_time(lambda: scan(model, rec, charts=False))
        t_all = best_time(lambda: monitor(model, scan(model, rec).y, rules))
        t_default = best_time(lambda: monitor(
            model, scan(model, rec, sample_contributions=False).y, rules))
        xbar = monitor(model, scan(model, rec, charts=False).y, rules).xbar  # (cycles, 1, G)
        t_rules = best_time(lambda: rules.flags(xbar, centre, sigma))
        series = [(xbar[c, 0], centre[0], sigma[0]) for c in range(LOOP_CYCLES)]
        start = time.perf_counter()
        slow = [loop_nelson(*s) for s in series]
        t_loop = time.perf_counter() - start

    fast = rules.flags(xbar[:LOOP_CYCLES, 0], centre[0], sigma[0])
    for c in range(LOOP_CYCLES):
        for rule in range(1, 9):
            np.testing.assert_array_equal(fast[rule][c], slow[c][rule])
    points = xbar.shape[0] * xbar.shape[2]
    loop_points = LOOP_CYCLES * xbar.shape[2]
    rate_rules = points / t_rules
    rate_loop = loop_points / t_loop
    print(f"\nSPC benchmark, one core, {CYCLES} cycles x {rec.n_samples} samples x 19 channels")
    print(f"  end to end (19 channels, PCA, Xbar-R, 8 rules, counts):   "
          f"{samples / t_stage / 1e6:6.2f} M samples/s ({t_stage * 1e3:.0f} ms)")
    print(f"    of which the 19 channels and their PCA scores:        "
          f"{samples / t_pre / 1e6:6.2f} M samples/s ({t_pre * 1e3:.0f} ms)")
    print(f"  all of spc.detect's charts, judge mpca (+ T2/SPE, MPCA, its contributions): "
          f"{samples / t_default / 1e6:6.2f} M samples/s ({t_default * 1e3:.0f} ms)")
    print(f"  the same + per-sample contributions (judges t2_spe, xbar_r, any): "
          f"{samples / t_all / 1e6:6.2f} M samples/s ({t_all * 1e3:.0f} ms)")
    print(f"  8 Nelson rules, vectorised: {rate_rules / 1e6:8.2f} M points/s")
    print(f"  8 Nelson rules, per-point loop: {rate_loop / 1e3:8.1f} k points/s "
          f"({LOOP_CYCLES} cycles)")
    print(f"  speed-up of the rules: {rate_rules / rate_loop:.0f}x")
    assert rate_rules >= 50 * rate_loop, "the vectorised rules are < 50x the per-point loop"


#: Most times one read of the 19 channels from memory that each path may take: the core path
#: (scores, Xbar-R, 8 rules, counts) and the default judge's stage path (+ per-sample T²/SPE,
#: MPCA and its contributions). One read runs at about 225 M samples/s on the shared 2-core
#: machine of docs/benchmarks.md: there these bounds are 10 and 5.4 M samples/s; the paths
#: took 11-15 and 28-34 reads there with another job running and the host itself busy.
CORE_READS, STAGE_READS = 22, 42
#: Timings of each path, the best kept: other jobs on the machine slow some of them.
CPU_REPEATS = 11


@pytest.mark.benchmark
def test_spc_stage_and_core_path_vs_memory_read() -> None:
    """The default judge's stage path and the chart core path against one read of the same
    19 float64 channels from memory (``np.sum``), CPU time of one thread, in the same run."""
    import os

    from robodiag_spc.settings import SpcSettings
    from threadpoolctl import threadpool_limits

    configs = {"preprocess": {"name": "spc_channels"}, "projection": {"name": "pca"},
               "chart": {"name": "xbar_r", "n": 5}}
    model = fit_model(make_recording(30, seed=1), configs, "delta_drv90l")
    rec = make_recording(CYCLES, "friction", severity=0.5, seed=2)
    settings = SpcSettings()
    assert settings.judge == "mpca"
    model.t2_spe.set_alpha(settings.alpha)  # as spc.detect sets the limits
    model.mpca.set_limits(settings.mpca_explained_variance, settings.mpca_alpha_t2,
                          settings.mpca_alpha_spe)
    rules = NelsonRules()
    samples = rec.n_cycles * rec.n_samples

    def core():
        return rules.counts(monitor(model, scan(model, rec, charts=False).y, rules).flags)

    def stage():  # what spc.detect computes for its default judge
        return monitor(model, scan(model, rec, sample_contributions=False).y, rules)

    with threadpool_limits(1):
        channels = model.preprocess.transform(rec)  # the same 19 float64 channels
        assert channels.shape == (CYCLES, rec.n_samples, 19)
        # the read and the two paths timed in turn, round after round, so that each best
        # time comes from the same minutes of the machine
        times = in_turn({"read": channels.sum, "core": core, "stage": stage}, CPU_REPEATS)
        t_read, t_core, t_stage = (min(times[k]) for k in ("read", "core", "stage"))
        wall_stage = best_time(stage)
    load = os.getloadavg()
    read_rate = samples / t_read
    print(f"\nSPC paths vs one memory read, one thread, CPU time, {CYCLES} cycles x "
          f"{rec.n_samples} samples x 19 channels, load average {load[0]:.1f} {load[1]:.1f}")
    print(f"  memory read of the 19 channels (np.sum): {read_rate / 1e6:7.1f} M samples/s "
          f"({t_read * 1e3:.1f} ms)")
    for label, t, limit in (("core path (scores, Xbar-R, 8 rules, counts)", t_core, CORE_READS),
                            ("stage path, judge mpca", t_stage, STAGE_READS)):
        print(f"  {label:44s}: {samples / t / 1e6:6.2f} M samples/s ({t * 1e3:.0f} ms), "
              f"{t / t_read:.1f}x the read (asserted <= {limit}x: "
              f"{read_rate / limit / 1e6:.1f} M samples/s at this read rate)")
    print(f"  stage path wall time {wall_stage * 1e3:.0f} ms "
          f"({samples / wall_stage / 1e6:.2f} M samples/s)")
    assert t_core <= CORE_READS * t_read, f"core path {t_core / t_read:.1f}x one read"
    assert t_stage <= STAGE_READS * t_read, f"stage path {t_stage / t_read:.1f}x one read"


@pytest.mark.benchmark
def test_spc_vibration_channel_throughput() -> None:
    """Preprocessing + PCA with the vibration channel (preprocess=spc_vibration) vs without."""
    from threadpoolctl import threadpool_limits

    vib = {"band_hz": [20.0, 50.0], "window": 25}
    plain_cfg = {"preprocess": {"name": "spc_channels"}, "projection": {"name": "pca"},
                 "chart": {"name": "xbar_r", "n": 5}}
    vib_cfg = {**plain_cfg, "preprocess": {"name": "spc_channels", "vibration": vib}}
    ref = make_recording(30, seed=1)
    rec = make_recording(CYCLES, "belt", seed=2)
    samples = rec.n_cycles * rec.n_samples
    rates = {}
    with threadpool_limits(1):
        for label, cfg in (("19 channels", plain_cfg), ("19 + vib_acc_z", vib_cfg)):
            model = fit_model(ref, cfg, "delta_drv90l")
            rates[label] = samples / best_time(
                lambda m=model: m.projection.transform(m.preprocess.transform(rec)))
    print(f"\nSPC vibration channel, one core, {CYCLES} cycles x {rec.n_samples} samples, "
          "preprocessing + PCA")
    for label, rate in rates.items():
        print(f"  {label:16s}: {rate / 1e6:6.2f} M samples/s")


@pytest.mark.benchmark
def test_spc_mpca_batch_chart_throughput() -> None:
    """Batch-level MPCA: fit on 30 reference cycles (30 leave-one-out SVDs), then T²/SPE and
    contributions of CYCLES cycles of 19 normalised channels, one core."""
    from robodiag_spc.mpca import MpcaChart
    from threadpoolctl import threadpool_limits

    rng = np.random.default_rng(0)
    ref = rng.standard_normal((30, 2411, 19))
    new = rng.standard_normal((CYCLES, 2411, 19))
    none = np.zeros(CYCLES, dtype=bool)
    with threadpool_limits(1):
        chart = MpcaChart().fit(ref)
        fit = best_time(lambda: MpcaChart().fit(ref), 3)
        stats = best_time(lambda: chart.statistics(new))
        contrib = best_time(lambda: chart.contributions(new, none, none))
        read = best_time(lambda: new.sum())
    n = CYCLES * 2411
    print(f"\nMPCA benchmark, one core: fit on 30 cycles {fit:.3f} s; T²/SPE of {CYCLES} cycles "
          f"{stats:.3f} s ({n / stats / 1e6:.1f} M samples/s, {stats / read:.0f}x one read of "
          f"the cycles' {new.nbytes / 1e6:.0f} MB, {read * 1e3:.1f} ms); contributions "
          f"{contrib:.3f} s")
    # the batch statistics are a few passes over the cycles (block means, one projection)
    assert stats <= 50 * read, f"T²/SPE {stats / read:.0f}x one read of the cycles"


#: (baseline seed, fault, severity, seed) of recordings no other benchmark or test tunes on.
HELD_OUT = [(11, "belt", 0.3, 13), (17, "friction", 0.8, 19), (23, "none", 0.0, 29)]


@pytest.mark.benchmark
@pytest.mark.parametrize(("fit_seed", "fault", "severity", "seed"), HELD_OUT)
def test_spc_paths_on_held_out_recordings(fit_seed, fault, severity, seed) -> None:
    """The core and default-judge stage paths on baselines and recordings of other seeds and
    fault severities (same sizes and fault kinds), against one memory read in the same run;
    the core path's bound asserted (the stage path measured 28-44x the read on these: printed
    only)."""
    from robodiag_spc.settings import SpcSettings
    from threadpoolctl import threadpool_limits

    configs = {"preprocess": {"name": "spc_channels"}, "projection": {"name": "pca"},
               "chart": {"name": "xbar_r", "n": 5}}
    model = fit_model(make_recording(30, seed=fit_seed), configs, "delta_drv90l")
    settings = SpcSettings()
    model.t2_spe.set_alpha(settings.alpha)
    model.mpca.set_limits(settings.mpca_explained_variance, settings.mpca_alpha_t2,
                          settings.mpca_alpha_spe)
    rec = (make_recording(CYCLES, fault, severity=severity, seed=seed) if fault != "none"
           else make_recording(CYCLES, seed=seed))
    rules = NelsonRules()
    samples = rec.n_cycles * rec.n_samples
    with threadpool_limits(1):
        channels = model.preprocess.transform(rec)
        times = in_turn({
            "read": channels.sum,
            "core": lambda: rules.counts(
                monitor(model, scan(model, rec, charts=False).y, rules).flags),
            "stage": lambda: monitor(model, scan(model, rec, sample_contributions=False).y,
                                     rules),
        }, CPU_REPEATS)
        t_read, t_core, t_stage = (min(times[k]) for k in ("read", "core", "stage"))
    print(f"\nheld out: baseline seed {fit_seed}, {fault} {severity} seed {seed}: read "
          f"{samples / t_read / 1e6:.0f} M samples/s; core {samples / t_core / 1e6:.2f} M "
          f"({t_core / t_read:.1f}x); stage {samples / t_stage / 1e6:.2f} M "
          f"({t_stage / t_read:.1f}x)")
    assert t_core <= CORE_READS * t_read, f"core path {t_core / t_read:.1f}x one read"
