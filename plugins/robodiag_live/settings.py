"""The ``monitor`` config group: how long a session runs, how alarms and verdicts go out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from robodiag.errors import ConfigError
from robodiag.settings import read_settings


@dataclass
class MonitorSettings:
    """Settings of a monitoring session (``+stage=monitor``), the ``monitor`` group.

    Attributes:
        cycles: stop after judging this many cycles (null: until the stream ends or a signal).
        duration: stop after this many seconds of wall time (null: no limit).
        fault_cycle: twin feed: the fault of ``fault=`` starts at this cycle (healthy before).
        window: cycles of verdict history kept in memory per robot (older ones are only in
            the verdict log).
        metrics_every: seconds between two flushes of the per-cycle metrics to MLflow.
        idle_timeout: seconds without any sample after which a stream counts as ended
            (null: wait for ever).
        quiet: no terminal line per verdict.
        blas_threads: threads of the linear-algebra library while the session runs (1: one
            core per robot, no thread contention in the latency).
        units: several units of the robot type watched by one monitor on one source (their
            ids, as their samples carry them), each judged against its own baseline (null:
            the run's robot alone).
    """

    cycles: int | None = None  # null: until the stream ends, SIGINT or SIGTERM
    duration: float | None = None  # seconds of wall time (null: no limit)
    fault_cycle: int = 10  # twin feed: first cycle under `fault`
    window: int = 100  # verdicts kept in memory per robot
    metrics_every: float = 2.0  # seconds between metric flushes to MLflow
    idle_timeout: float | None = 30.0  # seconds without samples that end a stream
    quiet: bool = False  # no terminal line per verdict
    blas_threads: int = 1  # BLAS threads during the session (null: the library's default)
    units: list[str] | None = None  # unit ids watched side by side (null: the run's robot)


def monitor_settings(node: Any) -> MonitorSettings:
    """The ``monitor`` node as settings; ConfigError naming a bad key or value."""
    out = read_settings(node, MonitorSettings, "monitor")
    for key in ("cycles", "fault_cycle", "window", "blas_threads"):
        value = getattr(out, key)
        if value is None and key in ("cycles", "blas_threads"):
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < (
                0 if key == "fault_cycle" else 1):
            raise ConfigError(f"monitor.{key}: must be a whole number >= "
                              f"{0 if key == 'fault_cycle' else 1}, got {value!r}")
    for key in ("duration", "metrics_every", "idle_timeout"):
        value = getattr(out, key)
        if value is None and key != "metrics_every":
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise ConfigError(f"monitor.{key}: must be a number of seconds > 0, got {value!r}")
    return out
