"""Monitor benchmarks: verdict latency, alarm-to-diagnosis latency, robots per core, and the
memory of a 24-hour stream (fast-forwarded).

Run: python -m pytest tests/bench_monitor.py -m benchmark -s

Each figure is asserted against a reference measured in the same run (the batch detect stage
per cycle, the batch diagnose stage, the memory after the first window of cycles); the
absolute figures and the targets are printed.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from robodiag.context import StageContext
from robodiag.recording import Recording
from robodiag.registry import get_stage
from robodiag.testing import synthetic_recording

PERIOD_S = 2411 * 0.006  # one DRV90L cycle: 2411 samples at 6 ms, 31 channels


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q))


def _log(run_dir) -> list[dict]:
    lines = (run_dir / "verdicts.jsonl").read_text().splitlines()
    return [v for v in map(json.loads, lines) if "verdict" in v]


@pytest.mark.benchmark
def test_verdict_latency_and_robots_per_core(tmp_path):
    from spc_support import config, run_baseline, run_detect

    cfg = config(**{"spc.judge": "xbar_r", "spc.center_ewma": 0.1, "spc.plot_cycles": 0})
    baseline = run_baseline(synthetic_recording(30, seed=1), cfg, tmp_path)
    cycles = Recording.concat([synthetic_recording(16, seed=2),
                               synthetic_recording(4, "friction", 2.0, seed=3)])
    run_detect(cycles, baseline, cfg, tmp_path)  # warm
    started = time.perf_counter()
    run_detect(cycles, baseline, cfg, tmp_path)
    batch_ms = 1000 * (time.perf_counter() - started) / cycles.n_cycles
    repeat = 50  # 1000 cycles
    live = {"name": "twin", "batch": 100, "repeat": repeat}
    run = tmp_path / "monitor"
    run.mkdir()
    node = cfg.copy()
    node.live, node.monitor = live, {"quiet": True, "window": 100}
    ctx = StageContext(stage="monitor", plugin="spc.monitor", run_dir=run, quiet=True)
    out = get_stage("spc.monitor").fn({"spc_baseline": baseline, "live_feed": cycles}, node, ctx)
    verdicts = _log(run)
    latency = [v["latency_ms"] for v in verdicts]
    p50, p99 = _percentile(latency, 50), _percentile(latency, 99)
    cpu = [v["judge_cpu_ms"] for v in verdicts]  # the judge's own CPU: what load cannot add
    cpu_ms = out["summary"]["cpu_ms_per_cycle"]
    robots = PERIOD_S * 1000 / cpu_ms
    print()
    print(f"{len(verdicts)} cycles of 2411 samples x 31 channels: latency last sample -> verdict "
          f"p50 {p50:.1f} ms, p99 {p99:.1f} ms (target p99 <= 20 ms); batch detect "
          f"{batch_ms:.1f} ms per cycle")
    print(f"CPU of the judge per verdict p50 {_percentile(cpu, 50):.1f} ms, p99 "
          f"{_percentile(cpu, 99):.1f} ms (the latency on an idle core)")
    print(f"CPU {cpu_ms:.1f} ms per cycle = {100 * cpu_ms / (PERIOD_S * 1000):.3f} % of a core "
          f"per robot at 6 ms sampling: {robots:.0f} robots per core (target >= 100)")
    assert len(verdicts) == cycles.n_cycles * repeat >= 1000
    assert [v["cycle"] for v in verdicts] == list(range(len(verdicts)))
    # the resident judge costs no more than the batch stage per cycle (plus the assembling)
    assert p50 <= 1.5 * batch_ms + 2.0, (p50, batch_ms)
    assert robots >= 100


@pytest.mark.benchmark
def test_diagnosis_latency_and_memory_of_a_24_hour_stream(tmp_path):
    import robodiag

    store = [f"tracking.path={tmp_path / 'mlflow.db'}", f"tracking.artifacts={tmp_path / 'art'}"]
    common = ["+robot=delta_drv90l", *store]
    robodiag.run([*common, "+stage=train", f"hydra.run.dir={tmp_path / 't'}"])  # the model
    diagnose = robodiag.run([*common, "+stage=diagnose", f"hydra.run.dir={tmp_path / 'd'}"])
    batch_diagnose_s = diagnose["stages"]["diagnose"]["seconds"]
    hours = 24
    repeat = int(np.ceil(hours * 3600 / PERIOD_S / 14))  # the feed: 10 healthy + 4 faulty
    summary = robodiag.run([*common, "+stage=monitor", f"live.repeat={repeat}",
                            "monitor.quiet=true", f"hydra.run.dir={tmp_path / 'm'}"])
    verdicts = _log(tmp_path / "m")
    diag = [v["diagnosis_ms"] for v in verdicts if v["verdict"] == "alarm"]
    latency = [v["latency_ms"] for v in verdicts]
    first, peak = summary["rss_mb_after_window"], summary["rss_mb_max"]
    print()
    print(f"{len(verdicts)} cycles = {len(verdicts) * PERIOD_S / 3600:.1f} h of DRV90L "
          f"operation; latency p50 {_percentile(latency, 50):.1f} ms, p99 "
          f"{_percentile(latency, 99):.1f} ms")
    print(f"{len(diag)} alarms: alarm -> diagnosis p50 {_percentile(diag, 50):.1f} ms, p99 "
          f"{_percentile(diag, 99):.1f} ms (target p99 <= 200 ms); batch +stage=diagnose "
          f"stage {1000 * batch_diagnose_s:.0f} ms")
    print(f"resident memory after the first 100 cycles {first:.0f} MB, at most {peak:.0f} MB "
          f"over {hours} h")
    from mlflow.tracking import MlflowClient

    run = MlflowClient(summary["tracking_uri"]).get_run(summary["session_run_id"])
    history = MlflowClient(summary["tracking_uri"]).get_metric_history(run.info.run_id, "alarm")
    assert run.info.status == "FINISHED"
    assert len(history) == len(verdicts) and {m.step for m in history} == set(range(len(verdicts)))
    assert len(verdicts) * PERIOD_S >= hours * 3600
    assert all(v["diagnosis"] == "friction_j5" for v in verdicts if v["verdict"] == "alarm")
    assert _percentile(diag, 99) <= 0.2 * 1000 * batch_diagnose_s
    assert peak <= first * 1.1 + 20, "memory grows with the stream"
