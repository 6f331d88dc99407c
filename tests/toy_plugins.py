"""Test-only plugins that drive the core: they count their calls so tests can see reuse."""

from __future__ import annotations

import time
from collections import Counter

import numpy as np

from robodiag.errors import DataError
from robodiag.registry import component, stage

calls: Counter[str] = Counter()


@component("rules", "toy_rules")
class ToyRules:
    """Flags values beyond z sigma (test component)."""

    def __init__(self, k: int = 3, z: float = 3.0, label: str | None = None) -> None:
        self.k = k
        self.z = z
        self.label = label

    rule_numbers = range(1, 2)

    def flags(self, values, center, sigma):
        return {1: np.abs(np.asarray(values) - center) > self.z * np.asarray(sigma)}

    def counts(self, flags):
        return {rule: f.sum(axis=-1) for rule, f in flags.items()}

    def alarm_thresholds(self):
        return {1: self.k}


@stage("toy.make", makes={"numbers": "numbers"}, config=("ext", "compare"))
def make(inputs, cfg, ctx):
    """Makes n numbers."""
    calls["make"] += 1
    if cfg.ext.toy.get("sleep"):  # long enough to be interrupted (signal tests)
        ctx.log("toy.make: sleeping")
        # short sleeps, as a computing stage runs bytecode often: the kernel may hand SIGTERM
        # to one of MLflow's threads, and CPython then runs the handler in the main thread only
        # when it next runs bytecode; one long time.sleep would not wake up for it
        deadline = time.monotonic() + float(cfg.ext.toy.sleep)
        while time.monotonic() < deadline:
            time.sleep(0.05)
    n = int(cfg.ext.toy.n)
    if n < 0:
        raise DataError(f"ext.toy.n must be >= 0, got {n}")
    return {"numbers": {"values": np.arange(n, dtype=float), "n": n},
            "metrics": {"n": float(n)}, "tags": {"size": str(n)}}


def _toy_file(cfg):
    path = cfg.ext.toy.get("file")
    return [path] if path else []


@stage("toy.double", needs={"numbers": "numbers"}, makes={"doubled": "numbers"},
       config=("ext", "schedule"), sources=_toy_file)
def double(inputs, cfg, ctx):
    """Doubles the numbers."""
    calls["double"] += 1
    values = inputs["numbers"]["values"] * 2 + cfg.schedule.work_hours
    return {"doubled": {"values": values, "n": int(values.size)},
            "files": {"doubled.txt": " ".join(map(str, values))}}


@stage("toy.judge", needs={"doubled": "numbers"}, config=("ext", "rules"), judges=True,
       cache=False)
def judge(inputs, cfg, ctx):
    """Faulty when the sum exceeds ext.toy.limit."""
    calls["judge"] += 1
    total = float(inputs["doubled"]["values"].sum())
    return {"summary": {"fault_detected": total > cfg.ext.toy.limit, "total": total},
            "text": f"total {total}"}


def _check_limit(cfg):
    if cfg.ext.toy.limit < 0:
        from robodiag.errors import ConfigError

        raise ConfigError(f"ext.toy.limit must be >= 0, got {cfg.ext.toy.limit}")


@stage("toy.after", needs={"doubled": "numbers"}, config=("ext",), cache=False,
       check=_check_limit)
def after(inputs, cfg, ctx):
    """A follow-up stage."""
    calls["after"] += 1
    return {"summary": {"after_ran": True}}


@stage("toy.fail", needs={"numbers": "numbers"}, makes={"broken": "numbers"})
def fail(inputs, cfg, ctx):
    """Always fails (a bug in a stage)."""
    calls["fail"] += 1
    raise RuntimeError("toy failure")


@stage("toy.wants_recording", needs={"numbers": "recording"}, makes={"x": "numbers"})
def wants_recording(inputs, cfg, ctx):
    """Declares a need of the wrong type."""
    return {"x": {}}


@stage("toy.loop_a", needs={"b": "numbers"}, makes={"a": "numbers"})
def loop_a(inputs, cfg, ctx):
    """Half of a cycle."""
    return {"a": {}}


@stage("toy.loop_b", needs={"a": "numbers"}, makes={"b": "numbers"})
def loop_b(inputs, cfg, ctx):
    """Other half of a cycle."""
    return {"b": {}}
