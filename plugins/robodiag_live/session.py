"""The resident monitoring session: cycles assembled from a live source, judged as they
complete, alarms diagnosed and published, verdicts logged (terminal, JSON lines, MLflow)."""

from __future__ import annotations

import gc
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
    """One terminal line: (unit,) cycle, verdict, joint, diagnosis, the alarm's source."""
    joint = f"joint {v['joint']}" if v.get("joint") else "-"
    diag = v.get("diagnosis") or "-"
    if v.get("confidence") is not None:
        diag += f" ({v['confidence']:.2f})"
    unit = f"  {v['unit']:<12}" if v.get("unit") else ""
    return (f"{unit}  cycle {v['cycle']:>5}  {v['verdict'].upper():<6}  {joint:<8}  "
            f"diagnosis {diag:<24}  {v.get('detail', '')}"[:112].rstrip())


class MetricLog:
    """Per-cycle metrics of a session run (step = cycle), written to the store by a thread
    of their own every `every` seconds, off the path from a cycle to its verdict."""

    def __init__(self, tracker: Any, run_id: str | None, every: float = 2.0) -> None:
        self.tracker, self.run_id, self.every = tracker, run_id, every
        self.pending: list[Any] = []
        self.lock = threading.Lock()
        self.failed: BaseException | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if run_id is not None and hasattr(tracker, "client"):
            self._thread = threading.Thread(target=self._writer, daemon=True,
                                            name="monitor-metrics")
            self._thread.start()

    def add(self, cycle: int, metrics: dict[str, float]) -> None:
        if self._thread is None:
            return
        if self.failed is not None:
            raise self.failed
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        items = [Metric(k, float(v), now, int(cycle)) for k, v in metrics.items()]
        with self.lock:
            self.pending += items

    def _writer(self) -> None:
        while not self._stop.wait(self.every):
            try:
                self.flush()
            except BaseException as exc:  # noqa: BLE001 - handed to the session's thread
                self.failed = exc
                return

    def flush(self) -> None:
        with self.lock:
            items, self.pending = self.pending, []
        for start in range(0, len(items), 500):
            self.tracker._call(self.tracker.client.log_batch, self.run_id,
                               metrics=items[start : start + 500])

    def close(self) -> None:
        """Stop the writer and write what is left (the session's thread)."""
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join()
        self._thread = None
        if self.failed is not None:
            raise self.failed
        self.flush()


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
    """A stream of one robot, or of several robots of one type (`units`: their ids, each
    with its own cycle buffer, counts and alarms; the judge tells them apart by the cycle's
    ``robot``): `live` (the ``live`` node: a live_source), `monitor` settings, the stream
    `spec` fields, and the twin `feed` (a Recording, a robot id -> Recording map, or None)."""

    def __init__(self, live: Any, monitor: Any = None, robot: str = "",
                 channels: tuple = (), n_samples: int = 0, sample_time: float = 0.0,
                 feed: Any = None, units: tuple = ()) -> None:
        if not live or "name" not in live:
            raise ConfigError("live: choose a live source, e.g. live=twin or live=mqtt")
        self.live = dict(live)
        self.settings = monitor_settings(monitor)
        self.spec = StreamSpec(robot, tuple(channels), int(n_samples), float(sample_time),
                               tuple(str(u) for u in units))
        self.feed = feed
        # the state of a running session (set by `run`)
        self.counts: dict[str, int] = {}
        self.per_unit: dict[str, dict[str, Any]] = {}
        self.first_alarm: int | None = None
        self.last_alarm: dict | None = None
        self.recent: deque[tuple[str, int, str]] = deque()  # bounded: `window` per robot
        self.latencies: deque[float] = deque()
        self.rss_after_window: float | None = None
        self.rss_max = 0.0
        self.metrics = MetricLog(None, None)

    def _events(self, events: list, out: Any) -> None:
        for ev in events:
            self.counts["events"] += 1
            self.counts["set_aside"] += "set aside" in ev.detail
            out.write(json.dumps(ev.as_dict()) + "\n")
            if not self.settings.quiet:
                unit = f"  {ev.robot:<12}" if self.spec.units else ""
                print(f"{unit}  cycle {ev.cycle:>5}  {ev.kind.upper()}: {ev.detail}",
                      flush=True)

    def _verdict(self, cyc: Any, judge: Judge, diagnose: Diagnose, source: Any,
                 out: Any) -> None:
        """Judge one complete cycle; diagnose and publish an alarm; log the verdict."""
        s, counts = self.settings, self.counts
        cpu = time.thread_time()
        v = judge(cyc)
        v["latency_ms"] = round(1000 * (time.perf_counter() - cyc.received), 3)
        v["judge_cpu_ms"] = round(1000 * (time.thread_time() - cpu), 3)  # load-independent
        self.latencies.append(v["latency_ms"])
        unit = self.per_unit.get(cyc.robot) if self.spec.units else None
        if unit is not None:
            v["unit"] = cyc.robot
            unit["cycles_judged"] += 1
        if v["verdict"] == "alarm":
            counts["alarms"] += 1
            if self.first_alarm is None:
                self.first_alarm = cyc.cycle
            if unit is not None:
                unit["alarmed_cycles"] += 1
                if unit["first_alarm_cycle"] is None:
                    unit["first_alarm_cycle"] = cyc.cycle
            t, cpu = time.perf_counter(), time.thread_time()
            d = diagnose(v)
            if d:
                v.update(d)
                v["diagnosis_ms"] = round(1000 * (time.perf_counter() - t), 3)
                v["diagnosis_cpu_ms"] = round(1000 * (time.thread_time() - cpu), 3)
            v["published"] = str(getattr(source, "alarm_target", self.live["name"]))
            source.publish({k: v[k] for k in v if k != "row"})
        counts["cycles"] += 1
        self.recent.append((cyc.robot, cyc.cycle, v["verdict"]))
        if v["verdict"] == "alarm":
            self.last_alarm = v
        if counts["cycles"] % 100 == 0 or counts["cycles"] == s.window:
            self.rss_max = max(self.rss_max, rss_mb())
            if counts["cycles"] == s.window:
                self.rss_after_window = rss_mb()
        out.write(json.dumps({k: v[k] for k in v if k != "metrics"}, default=str) + "\n")
        if not s.quiet:
            print(verdict_line(v), flush=True)
        metrics = {"alarm": float(v["verdict"] == "alarm"), "latency_ms": v["latency_ms"],
                   **v.get("metrics", {})}
        if unit is not None:  # one series per unit: <unit>/alarm, ...
            metrics = {f"{cyc.robot}/{k}": x for k, x in metrics.items()}
        self.metrics.add(cyc.cycle, metrics)

    def _loop(self, source: Any, judge: Judge, diagnose: Diagnose, out: Any,
              stop: Stopper) -> str:
        """Receive, assemble and judge until something ends the session; say what did."""
        s = self.settings
        assemblers = {robot: CycleAssembler(self.spec) for robot in self.spec.robots}
        started = last_data = time.perf_counter()
        where = f"live source {self.live['name']}"
        while True:
            if stop.signal:
                return stop.signal
            if s.duration is not None and time.perf_counter() - started >= s.duration:
                return f"monitor.duration={s.duration:g} s"
            batches = source.receive(0.2)
            if batches is None:
                return "stream ended"
            now = time.perf_counter()
            if batches:
                last_data = now
            elif s.idle_timeout is not None and now - last_data > s.idle_timeout:
                return f"no sample for monitor.idle_timeout={s.idle_timeout:g} s"
            for batch in batches:
                assembler = assemblers.get(batch.robot)
                if assembler is None:  # a robot of the topic tree this monitor does not watch
                    continue
                check_sample_time(batch, self.spec, where)
                cycles, events = assembler.add(batch)
                self._events(events, out)
                for cyc in cycles:
                    self._verdict(cyc, judge, diagnose, source, out)
                    if s.cycles is not None and self.counts["cycles"] >= s.cycles:
                        return f"monitor.cycles={s.cycles}"

    def _finish(self, tracker: Any, run_id: str | None, status: str, reason: str,
                log_path: Path) -> None:
        """Flush the metrics, log the verdict history and end the session run (FAILED when
        that fails)."""
        try:
            self.metrics.close()
            if run_id is not None:
                tracker.log_stage(run_id, {"cycles": self.counts["cycles"],
                                           "alarms": self.counts["alarms"]},
                                  None, {"ended_by": reason})
                folder = log_path.parent / "session"
                folder.mkdir(exist_ok=True)
                (folder / "verdicts.jsonl").write_bytes(log_path.read_bytes())
                tracker.log_stage(run_id, {}, folder)
        except BaseException:
            status = "FAILED"  # metrics or the history not stored: never a finished run
            raise
        finally:
            if run_id is not None:
                tracker.end(run_id, status)

    def run(self, judge: Judge, diagnose: Diagnose, ctx: Any) -> dict:
        from threadpoolctl import threadpool_limits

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
        self.metrics = MetricLog(tracker, run_id, s.metrics_every)
        self.counts = {"cycles": 0, "alarms": 0, "set_aside": 0, "events": 0}
        self.first_alarm = None
        self.last_alarm = None
        self.per_unit = {u: {"cycles_judged": 0, "alarmed_cycles": 0, "first_alarm_cycle": None}
                         for u in self.spec.units}
        # bounded history: `window` verdicts per robot
        self.recent = deque(maxlen=s.window * len(self.spec.robots))
        self.latencies = deque(maxlen=10000)
        self.rss_after_window, self.rss_max = None, rss_mb()
        cpu0 = time.process_time()
        status, reason = "FAILED", "error"
        try:
            with Stopper() as stop, log_path.open("w", buffering=1) as out, \
                    threadpool_limits(limits=s.blas_threads):
                source.open(self.spec, self.feed)
                gc.collect()
                gc.freeze()  # what start-up loaded is never scanned again (no 100 ms pauses)
                reason = self._loop(source, judge, diagnose, out, stop)
            status = "FINISHED"
        finally:
            gc.unfreeze()
            source.close()
            self._finish(tracker, run_id, status, reason, log_path)
        return self._outputs(reason, time.process_time() - cpu0, log_path, run_id)

    def _outputs(self, reason: str, cpu: float, log_path: Path, run_id: str | None) -> dict:
        counts, lat = self.counts, sorted(self.latencies)
        summary: dict[str, Any] = {
            "fault_detected": counts["alarms"] > 0,
            "cycles_judged": counts["cycles"],
            "alarmed_cycles": counts["alarms"],
            "first_alarm_cycle": self.first_alarm,
            "set_aside_cycles": counts["set_aside"],
            "stream_events": counts["events"],
            "ended_by": reason,
            "latency_p50_ms": lat[len(lat) // 2] if lat else None,
            "latency_p99_ms": lat[int(0.99 * (len(lat) - 1))] if lat else None,
            "latency_max_ms": lat[-1] if lat else None,
            "cpu_ms_per_cycle": round(1000 * cpu / max(counts["cycles"], 1), 3),
            "rss_mb_after_window": self.rss_after_window,
            "rss_mb_max": round(max(self.rss_max, rss_mb()), 1),
            "verdict_log": str(log_path),
            "session_run_id": run_id,
            "recent_alarmed_cycles": [c for _, c, v in self.recent if v == "alarm"],
        }
        if self.spec.units:
            summary["units"] = self.per_unit
            summary["alarmed_units"] = [u for u, c in self.per_unit.items()
                                        if c["alarmed_cycles"]]
        if self.last_alarm is not None and self.last_alarm.get("diagnosis"):
            summary["diagnosis"] = self.last_alarm["diagnosis"]
        first = self.first_alarm
        text = (f"monitor: {counts['cycles']} cycle(s) judged, {counts['alarms']} alarmed"
                + (f" (first at cycle {first})" if first is not None else "")
                + f", {counts['set_aside']} set aside, {counts['events']} stream event(s); "
                f"ended by {reason}; verdicts in {log_path}")
        return {"summary": summary, "text": text,
                "metrics": {"cycles_judged": float(counts["cycles"]),
                            "alarmed_cycles": float(counts["alarms"])}}
