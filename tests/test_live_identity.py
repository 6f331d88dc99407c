"""Batch and streamed verdicts of the same recording are identical, for spc and fpde: the
recording goes through the in-process twin transport in batches, is reassembled into cycles,
judged by the monitor stages, and compared with the batch detect stages' tables."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fpde_synth import recording as fpde_recording
from omegaconf import OmegaConf
from spc_support import config as spc_config
from spc_support import run_baseline, run_detect

from robodiag.context import StageContext
from robodiag.recording import Recording
from robodiag.registry import get_stage
from robodiag.testing import synthetic_recording

LABELS = ("condition", "fault", "seed")


def _stream_stage(name, inputs, cfg, tmp_path, batch=97):
    cfg = OmegaConf.merge(cfg, {"live": {"name": "twin", "batch": batch},
                                "monitor": {"quiet": True}})
    context = StageContext(stage="monitor", plugin=name, run_dir=tmp_path, quiet=True)
    out = get_stage(name).fn(inputs, cfg, context)
    lines = [json.loads(x) for x in (tmp_path / "verdicts.jsonl").read_text().splitlines()]
    return out, [v for v in lines if "verdict" in v], [v for v in lines if "event" in v]


@pytest.fixture(scope="module")
def spc_data(tmp_path_factory):
    ref = synthetic_recording(30, seed=1)
    baseline = run_baseline(ref, spc_config(), tmp_path_factory.mktemp("baseline"))
    stream = Recording.concat([synthetic_recording(6, seed=2),
                               synthetic_recording(2, "friction", 1.0, seed=3),
                               synthetic_recording(2, seed=4),
                               synthetic_recording(2, "friction", 3.0, seed=5),
                               synthetic_recording(2, "belt", 1.0, seed=6),
                               synthetic_recording(2, seed=7)])
    return baseline, stream


@pytest.mark.parametrize("spc", [{"judge": "xbar_r", "center_ewma": 0.1},
                                 {"judge": "mpca"},
                                 {"judge": "any", "segments": 3}])
def test_spc_streamed_verdicts_equal_the_batch_ones(spc_data, spc, tmp_path):
    baseline, stream = spc_data  # the spc settings do not enter the baseline
    cfg = spc_config(**{f"spc.{k}": v for k, v in spc.items()}, **{"spc.plot_cycles": 0})
    batch = run_detect(stream, baseline, cfg, tmp_path)["spc_detection"]
    out, verdicts, events = _stream_stage(
        "spc.monitor", {"spc_baseline": baseline, "live_feed": stream}, cfg, tmp_path)
    assert events == []
    assert [v["cycle"] for v in verdicts] == list(range(stream.n_cycles))
    rows = [{k: r[k] for k in r if k not in LABELS} for r in batch["table"]]
    streamed = [{k: v["row"][k] for k in v["row"] if k not in LABELS} for v in verdicts]
    assert streamed == rows
    alarmed = [v["cycle"] for v in verdicts if v["verdict"] == "alarm"]
    assert alarmed == sorted({a["cycle"] for a in batch["alarms"]})
    assert [v["joint"] for v in verdicts] == [r["top_joint"] or None for r in batch["table"]]
    assert out["summary"]["alarmed_cycles"] == batch["summary"]["n_alarmed"]
    assert alarmed, "the friction cycles must alarm, or the comparison proves little"
    assert len(alarmed) < stream.n_cycles


def test_fpde_streamed_verdicts_equal_the_batch_ones(tmp_path):
    from test_fpde_stages import CASE, config, run

    cfg = config()
    bounds = run("fpde.bounds", {"reference": fpde_recording([[]])}, cfg, tmp_path)[
        "fpde_bounds"]
    stream = fpde_recording([[], CASE, [], CASE[:2], [CASE[3]]], seed=3)
    batch = run("fpde.detect", {"recordings": stream, "fpde_bounds": bounds}, cfg,
                tmp_path)["fpde_detection"]
    out, verdicts, events = _stream_stage(
        "fpde.monitor", {"fpde_bounds": bounds, "live_feed": stream}, cfg, tmp_path, batch=333)
    assert events == []
    assert [v["cycle"] for v in verdicts] == list(range(stream.n_cycles))
    for v, faults, reaction in zip(verdicts, batch["faults"], batch["reactions"], strict=True):
        assert v["intervals"] == {str(j + 1): f for j, f in enumerate(faults) if f}
        assert v["reaction"] == reaction["action"]
    assert [v["verdict"] == "alarm" for v in verdicts] == batch["fault_detected"].tolist()
    assert out["summary"]["alarmed_cycles"] == int(np.sum(batch["fault_detected"]))
    assert 0 < out["summary"]["alarmed_cycles"] < stream.n_cycles
