"""Monitor benchmarks: verdict latency, alarm-to-diagnosis latency, robots per core, and the
memory of a 24-hour stream (fast-forwarded).

Run: python -m pytest tests/bench_monitor.py -m benchmark -s

Each figure is asserted against a reference measured in the same run (the batch detect stage
per cycle, the batch diagnose stage, the memory after the first window of cycles); the
absolute figures and the targets are printed. The diagnosis model is a small fleet's (12
units, trained in about a minute by the `fleet_store` fixture), not the default fleet's.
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


@pytest.fixture(scope="module")
def fleet_store(tmp_path_factory):
    """A store with a small fleet model trained in it (12 units, joints 2 and 5: about a
    minute, where the default fleet takes many), and the command line that uses it."""
    import robodiag

    tmp = tmp_path_factory.mktemp("fleet")
    common = ["+robot=delta_drv90l", "fleet=small", "acquire.diagnostic.current=2",
              f"tracking.path={tmp / 'mlflow.db'}", f"tracking.artifacts={tmp / 'art'}"]
    robodiag.run([*common, "+stage=train", f"hydra.run.dir={tmp / 'train'}"])
    return tmp, common


@pytest.mark.benchmark
def test_alarm_to_diagnosis_latency(fleet_store):
    import os

    import robodiag

    tmp, common = fleet_store
    diagnose = robodiag.run([*common, "+stage=diagnose", f"hydra.run.dir={tmp / 'd'}"])
    batch_s = diagnose["stages"]["diagnose"]["seconds"]
    batch_answer = diagnose["stages"]["diagnose"]["summary"]["diagnosis"]
    # the feed: 2 healthy cycles, then the 4 cycles of the friction fault, 100 times over
    load = os.getloadavg()
    robodiag.run([*common, "+stage=monitor", "monitor.fault_cycle=2", "live.repeat=100",
                  "monitor.quiet=true", f"hydra.run.dir={tmp / 'm'}"])
    load = max(load[0], os.getloadavg()[0])
    alarms = [v for v in _log(tmp / "m") if v["verdict"] == "alarm"]
    wall = [v["diagnosis_ms"] for v in alarms]
    cpu = [v["diagnosis_cpu_ms"] for v in alarms]
    p50, p99 = _percentile(wall, 50), _percentile(wall, 99)
    print()
    print(f"{len(alarms)} alarms, load average {load:.1f} on {os.cpu_count()} cores: alarm -> "
          f"diagnosis p50 {p50:.1f} ms, p99 {p99:.1f} ms (asserted p99 <= 0.2 x the batch "
          f"stage); its CPU p50 "
          f"{_percentile(cpu, 50):.1f} ms, p99 {_percentile(cpu, 99):.1f} ms; batch "
          f"+stage=diagnose stage {1000 * batch_s:.0f} ms")
    assert len(alarms) == 400
    # the same diagnosis as the batch stage, from the model loaded once
    assert {v["diagnosis"] for v in alarms} == {batch_answer}
    assert p99 <= 0.2 * 1000 * batch_s, (p99, batch_s)


@pytest.mark.benchmark
def test_memory_of_a_24_hour_stream_ended_by_sigterm(fleet_store):
    """A day of DRV90L cycles fast-forwarded through one monitor process, which SIGTERM
    ends: its memory stays flat, its session run is FINISHED, its verdict log complete."""
    import signal
    import subprocess
    import sys

    from mlflow.tracking import MlflowClient

    tmp, common = fleet_store
    hours = 24
    needed = int(np.ceil(hours * 3600 / PERIOD_S))  # cycles in 24 h
    repeat = 2 * int(np.ceil(needed / 14))  # the feed (10 healthy + 4 faulty) outlasts it
    run_dir = tmp / "day"
    proc = subprocess.Popen(
        [sys.executable, "-m", "robodiag", *common, "+stage=monitor", f"live.repeat={repeat}",
         "monitor.quiet=true", f"hydra.run.dir={run_dir}"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    log = run_dir / "verdicts.jsonl"
    judged = 0
    while proc.poll() is None and judged < needed:
        time.sleep(1.0)
        if log.exists():
            with log.open() as f:
                judged = sum(1 for _ in f)
    assert proc.poll() is None, proc.communicate()[0][-2000:]
    proc.send_signal(signal.SIGTERM)
    output, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, output[-2000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    stage = summary["stages"]["monitor"]["summary"]
    verdicts = _log(run_dir)
    first, peak = stage["rss_mb_after_window"], stage["rss_mb_max"]
    print()
    print(f"{len(verdicts)} cycles = {len(verdicts) * PERIOD_S / 3600:.1f} h of DRV90L "
          f"operation, {stage['alarmed_cycles']} alarmed and diagnosed; ended by "
          f"{stage['ended_by']}")
    print(f"resident memory after the first 100 cycles {first:.0f} MB, at most {peak:.0f} MB "
          f"over the stream (bound: {first * 1.1 + 20:.0f} MB)")
    assert stage["ended_by"] == "SIGTERM"
    assert len(verdicts) * PERIOD_S >= hours * 3600
    # the log is complete: every cycle judged, once, in order, as many as the summary says
    assert [v["cycle"] for v in verdicts] == list(range(len(verdicts)))
    assert stage["cycles_judged"] == len(verdicts)
    client = MlflowClient(summary["tracking_uri"])
    run = client.get_run(stage["session_run_id"])
    assert run.info.status == "FINISHED"
    history = client.get_metric_history(run.info.run_id, "alarm")
    assert sorted(m.step for m in history) == list(range(len(verdicts)))
    assert sum(m.value for m in history) == stage["alarmed_cycles"]
    assert peak <= first * 1.1 + 20, "memory grows with the stream"
