"""The resident monitoring session: cycles assembled from a live source, judged as they
complete, alarms diagnosed and published, verdicts logged (terminal, JSON lines, MLflow)."""

from __future__ import annotations

import json
import signal
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

from robodiag.errors import ConfigError
from robodiag.registry import component, create_from_config
from robodiag_live.assembler import CycleAssembler
from robodiag_live.settings import monitor_settings
from robodiag_live.stream import StreamSpec, check_sample_time

Judge = Callable[[Any], dict]
Diagnose = Callable[[dict], dict | None]


def rss_mb() -> float:
    """Resident memory of this process, MB (Linux /proc; 0 where unavailable)."""
    import os

    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        return 0.0


def verdict_line(v: dict) -> str:
    """One terminal line: cycle, verdict, joint, diagnosis, latency."""
    joint = f"joint {v['joint']}" if v.get("joint") else "-"
    diag = v.get("diagnosis") or "-"
    if v.get("confidence") is not None:
        diag += f" ({v['confidence']:.2f})"
    return (f"  cycle {v['cycle']:>5}  {v['verdict'].upper():<6}  {joint:<8}  "
            f"diagnosis {diag:<24}  {v.get('detail', '')}"[:100].rstrip())


class MetricLog:
    """Per-cycle metrics of a session run (step = cycle), flushed in batches."""

    def __init__(self, tracker: Any, run_id: str | None) -> None:
        self.tracker, self.run_id = tracker, run_id
        self.pending: list[Any] = []

    def add(self, cycle: int, metrics: dict[str, float]) -> None:
        if self.run_id is None or not hasattr(self.tracker, "client"):
            return
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        self.pending += [Metric(k, float(v), now, int(cycle)) for k, v in metrics.items()]

    def flush(self) -> None:
        if not self.pending:
            return
        items, self.pending = self.pending, []
        for start in range(0, len(items), 500):
            self.tracker._call(self.tracker.client.log_batch, self.run_id,
                               metrics=items[start : start + 500])


class Stopper:
    """SIGINT/SIGTERM set a flag the session loop checks (handlers restored on exit)."""

    def __init__(self) -> None:
        self.signal: str | None = None
        self.saved: dict[int, Any] = {}

    def __enter__(self) -> Stopper:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.saved[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, _frame: Any) -> None:
        self.signal = signal.Signals(signum).name

    def __exit__(self, *_: Any) -> None:
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)


@component("session", "resident")
class ResidentSession:
    """One robot's stream: `live` (the ``live`` node: a live_source), `monitor` settings,
    the stream `spec` fields, and the twin `feed` (a Recording, or None)."""

    def __init__(self, live: Any = None, monitor: Any = None, robot: str = "",
                 channels: tuple = (), n_samples: int = 0, sample_time: float = 0.0,
                 feed: Any = None) -> None:
        if not live or "name" not in live:
            raise ConfigError("live: choose a live source, e.g. live=twin or live=mqtt")
        self.live = dict(live)
        self.settings = monitor_settings(monitor)
        self.spec = StreamSpec(robot, tuple(channels), int(n_samples), float(sample_time))
        self.feed = feed

    def run(self, judge: Judge, diagnose: Diagnose, ctx: Any) -> dict:
        s = self.settings
        source = create_from_config("live_source", self.live, "live")
        log_path = Path(ctx.run_dir) / "verdicts.jsonl"
        log_path.parent.mkdir(parents=True, exist_ok=True)
        tracker = getattr(ctx, "models", None)
        run_id = None
        if tracker is not None and hasattr(tracker, "client"):
            run_id = tracker.start_stage(
                f"monitor session · {self.spec.robot}",
                {"robodiag.kind": "monitor_session", "robot": self.spec.robot,
                 "live": str(self.live["name"])})
        metrics = MetricLog(tracker, run_id)
        window: deque[dict] = deque(maxlen=s.window)
        counts = {"cycles": 0, "alarms": 0, "set_aside": 0, "events": 0}
        first_alarm: int | None = None
        latencies: deque[float] = deque(maxlen=10000)
        status, reason = "FAILED", "error"
        assembler = CycleAssembler(self.spec)
        started = last_flush = last_data = time.perf_counter()
        cpu0 = time.process_time()
        memory = {"rss_mb_after_window": None, "rss_mb_max": rss_mb()}
        from threadpoolctl import threadpool_limits

        try:
            with Stopper() as stop, log_path.open("w", buffering=1) as out, \
                    threadpool_limits(limits=s.blas_threads):
                source.open(self.spec, self.feed)
                reason = "stream ended"
                while True:
                    if stop.signal:
                        reason = stop.signal
                        break
                    if s.duration is not None and time.perf_counter() - started >= s.duration:
                        reason = f"monitor.duration={s.duration:g} s"
                        break
                    batches = source.receive(0.2)
                    if batches is None:
                        break
                    now = time.perf_counter()
                    if batches:
                        last_data = now
                    elif s.idle_timeout is not None and now - last_data > s.idle_timeout:
                        reason = f"no sample for monitor.idle_timeout={s.idle_timeout:g} s"
                        break
                    done_all = False
                    for batch in batches:
                        if batch.robot != self.spec.robot:
                            continue
                        check_sample_time(batch, self.spec, f"live source {self.live['name']}")
                        cycles, events = assembler.add(batch)
                        for ev in events:
                            counts["events"] += 1
                            counts["set_aside"] += "set aside" in ev.detail
                            out.write(json.dumps(ev.as_dict()) + "\n")
                            if not s.quiet:
                                print(f"  cycle {ev.cycle:>5}  {ev.kind.upper()}: {ev.detail}",
                                      flush=True)
                        for cyc in cycles:
                            v = judge(cyc)
                            v["latency_ms"] = round(1000 * (time.perf_counter() - cyc.received),
                                                    3)
                            latencies.append(v["latency_ms"])
                            if v["verdict"] == "alarm":
                                counts["alarms"] += 1
                                first_alarm = cyc.cycle if first_alarm is None else first_alarm
                                t = time.perf_counter()
                                d = diagnose(v)
                                if d:
                                    v.update(d)
                                    v["diagnosis_ms"] = round(1000 * (time.perf_counter() - t),
                                                              3)
                                v["published"] = str(getattr(source, "alarm_target",
                                                             self.live["name"]))
                                source.publish({k: v[k] for k in v if k != "row"})
                            counts["cycles"] += 1
                            window.append(v)
                            if counts["cycles"] % 100 == 0 or counts["cycles"] == s.window:
                                memory["rss_mb_max"] = max(memory["rss_mb_max"], rss_mb())
                                if counts["cycles"] == s.window:
                                    memory["rss_mb_after_window"] = rss_mb()
                            out.write(json.dumps({k: v[k] for k in v if k != "metrics"},
                                                 default=str) + "\n")
                            if not s.quiet:
                                print(verdict_line(v), flush=True)
                            metrics.add(cyc.cycle, {"alarm": float(v["verdict"] == "alarm"),
                                                    "latency_ms": v["latency_ms"],
                                                    **v.get("metrics", {})})
                            if s.cycles is not None and counts["cycles"] >= s.cycles:
                                done_all = True
                                break
                        if done_all:
                            break
                    if done_all:
                        reason = f"monitor.cycles={s.cycles}"
                        break
                    if time.perf_counter() - last_flush >= s.metrics_every:
                        metrics.flush()
                        last_flush = time.perf_counter()
            status = "FINISHED"
        finally:
            source.close()
            try:
                metrics.flush()
                if run_id is not None:
                    tracker.log_stage(run_id, {"cycles": counts["cycles"],
                                               "alarms": counts["alarms"]},
                                      None, {"ended_by": reason})
                    with_log = log_path.parent / "session"
                    with_log.mkdir(exist_ok=True)
                    (with_log / "verdicts.jsonl").write_bytes(log_path.read_bytes())
                    tracker.log_stage(run_id, {}, with_log)
            finally:
                if run_id is not None:
                    tracker.end(run_id, status)
        lat = sorted(latencies)
        cpu = time.process_time() - cpu0
        summary = {
            "fault_detected": counts["alarms"] > 0,
            "cycles_judged": counts["cycles"],
            "alarmed_cycles": counts["alarms"],
            "first_alarm_cycle": first_alarm,
            "set_aside_cycles": counts["set_aside"],
            "stream_events": counts["events"],
            "ended_by": reason,
            "latency_p50_ms": lat[len(lat) // 2] if lat else None,
            "latency_p99_ms": lat[int(0.99 * (len(lat) - 1))] if lat else None,
            "latency_max_ms": lat[-1] if lat else None,
            "cpu_ms_per_cycle": round(1000 * cpu / max(counts["cycles"], 1), 3),
            "rss_mb_after_window": memory["rss_mb_after_window"],
            "rss_mb_max": round(max(memory["rss_mb_max"], rss_mb()), 1),
            "verdict_log": str(log_path),
            "session_run_id": run_id,
        }
        last = [v for v in window if v["verdict"] == "alarm"][-1:] or [None]
        if last[0] is not None and last[0].get("diagnosis"):
            summary["diagnosis"] = last[0]["diagnosis"]
        text = (f"monitor: {counts['cycles']} cycle(s) judged, {counts['alarms']} alarmed"
                + (f" (first at cycle {first_alarm})" if first_alarm is not None else "")
                + f", {counts['set_aside']} set aside, {counts['events']} stream event(s); "
                f"ended by {reason}; verdicts in {log_path}")
        return {"summary": summary, "text": text,
                "metrics": {"cycles_judged": float(counts["cycles"]),
                            "alarmed_cycles": float(counts["alarms"])},
                "files": {"verdicts.jsonl": log_path.read_text()}}
