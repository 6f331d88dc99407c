"""The cycle assembler's reports (gap, duplicate, out of order, clock jump), the session's
bad-input errors, its bounded state, and SIGTERM ending it with the log complete."""

from __future__ import annotations

import json
import os
import signal
import threading

import numpy as np
import pytest
from robodiag_live.assembler import CycleAssembler
from robodiag_live.stream import Batch, StreamSpec, channel_names, decode, encode

from robodiag.context import StageContext
from robodiag.errors import DataError
from robodiag.registry import create
from robodiag.testing import synthetic_recording

SPEC = StreamSpec("r", ("a", "b"), 10, 0.01)


def batch(cycle, start, n=5, t0=None, dt=0.01):
    t0 = cycle * 0.1 + start * dt if t0 is None else t0
    return Batch("r", cycle, start, t0, dt, 10, np.full((n, 2), float(cycle)))


def feed(asm, batches):
    done, events = [], []
    for b in batches:
        d, e = asm.add(b)
        done += [c.cycle for c in d]
        events += [(x.kind, x.cycle) for x in e]
    return done, events


def test_in_order_batches_complete_each_cycle_once():
    done, events = feed(CycleAssembler(SPEC), [batch(0, 0), batch(0, 5), batch(1, 0),
                                               batch(1, 5)])
    assert done == [0, 1] and events == []


def test_stream_faults_are_reported_and_their_cycle_set_aside():
    asm = CycleAssembler(SPEC)
    done, events = feed(asm, [
        batch(0, 0), batch(0, 5), batch(0, 5),  # a redelivered batch: dropped
        batch(1, 0), batch(2, 0), batch(2, 5),  # cycle 1 never finishes: set aside
        batch(3, 5),  # cycle 3 starts late (its first samples lost)
        batch(4, 0), batch(4, 5, t0=0.9),  # the controller clock jumps
        batch(6, 0), batch(6, 5),  # cycle 5 never arrives
        batch(5, 0),  # ... and turns up late: out of the stream's order
    ])
    assert done == [0, 2, 6]
    assert events == [("duplicate", 0), ("gap", 1), ("gap", 3), ("clock_jump", 4),
                      ("gap", 6), ("out_of_order", 5)]


def test_payload_round_trip_and_channel_map():
    b = batch(3, 5)
    back = decode(encode(b, ("x", "y")), SPEC, channel_names({"x": "a", "y": "b"}), "here")
    assert (back.cycle, back.start, back.t0) == (3, 5, b.t0)
    np.testing.assert_array_equal(back.values, b.values)
    assert channel_names([{"key": "pos_{j}", "joints": [1, 2], "kind": "q_fb"},
                          {"key": "acc", "channel": "acc_z"}]) == {
        "pos_1": "q_fb_1", "pos_2": "q_fb_2", "acc": "acc_z"}
    with pytest.raises(DataError, match="lacks channel\\(s\\) b"):
        decode(encode(b, ("x", "z")), SPEC, {"x": "a"}, "here")


def _session(rec, tmp_path, dt=None, **monitor):
    session = create("session", "resident", live={"name": "twin", "batch": 500},
                     monitor={"quiet": True, **monitor}, robot="delta_drv90l",
                     channels=rec.channel_names, n_samples=rec.n_samples,
                     sample_time=dt or rec.sample_time, feed=rec)
    ctx = StageContext(stage="monitor", plugin="test", run_dir=tmp_path, quiet=True)
    return session.run(lambda c: {"robot": "delta_drv90l", "cycle": c.cycle,
                                  "verdict": "normal", "joint": None}, lambda v: None, ctx)


def test_a_stream_sampled_unlike_the_baseline_is_refused(tmp_path):
    rec = synthetic_recording(1, seed=1)
    with pytest.raises(DataError, match="sampled every 0.006 s, the baseline every 0.01 s"):
        _session(rec, tmp_path, dt=0.01)


def test_sigterm_ends_the_session_with_a_complete_log(tmp_path):
    rec = synthetic_recording(3, seed=1)
    threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGTERM)).start()
    session = create("session", "resident", live={"name": "twin", "batch": 500, "rate": 20.0},
                     monitor={"quiet": True}, robot="delta_drv90l",
                     channels=rec.channel_names, n_samples=rec.n_samples,
                     sample_time=rec.sample_time, feed=rec)
    ctx = StageContext(stage="monitor", plugin="test", run_dir=tmp_path, quiet=True)
    out = session.run(lambda c: {"robot": "r", "cycle": c.cycle, "verdict": "normal",
                                 "joint": None}, lambda v: None, ctx)
    assert out["summary"]["ended_by"] == "SIGTERM"
    lines = (tmp_path / "verdicts.jsonl").read_text().splitlines()
    assert [json.loads(x)["cycle"] for x in lines] == list(range(len(lines)))
    assert len(lines) < rec.n_cycles  # stopped before the stream's end (0.7 s per cycle)


class _LostStore:
    """A tracking store that stops answering once the session has started."""

    client = type("Client", (), {"log_batch": None})()

    def __init__(self) -> None:
        self.ended: list[tuple[str, str]] = []

    def start_stage(self, name, tags, params=None):
        return "session-run"

    def _call(self, fn, *args, **kwargs):
        raise OSError("the store stopped answering")

    def log_stage(self, *args, **kwargs):
        self._call(None)

    def end(self, run_id, status):
        self.ended.append((run_id, status))


def test_metrics_that_cannot_be_stored_leave_the_session_run_failed(tmp_path):
    rec = synthetic_recording(2, seed=1, n_samples=200)
    store = _LostStore()
    session = create("session", "resident", live={"name": "twin", "batch": 100},
                     monitor={"quiet": True, "metrics_every": 0.05}, robot="delta_drv90l",
                     channels=rec.channel_names, n_samples=rec.n_samples,
                     sample_time=rec.sample_time, feed=rec)
    ctx = StageContext(stage="monitor", plugin="test", run_dir=tmp_path, quiet=True,
                       models=store)
    with pytest.raises(OSError, match="stopped answering"):
        session.run(lambda c: {"robot": "r", "cycle": c.cycle, "verdict": "normal",
                               "joint": None}, lambda v: None, ctx)
    assert store.ended == [("session-run", "FAILED")]
