"""Several units of one robot type in one monitor, each judged against its own baseline:
three units side by side on one stream, one of them faulty; a unit whose draw differs from
the others is normal against its own baseline (and would alarm against another's)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from robodiag_spc.monitor import channel_specs, cycle_verdict, unit_verdicts
from robodiag_spc.settings import parse_settings
from robodiag_spc.units import unit_list
from spc_support import config, run_baseline

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag.registry import create, create_from_config
from robodiag.testing import synthetic_recording

SAMPLES = 300  # short cycles: the test takes a second
RIPPLE = 1.0  # the drive-train ripple of unit cell3-arm02's own draw


def _unit(seed: int, cycles: int, ripple: float = 0.0, fault: str = "none") -> Recording:
    """A unit's cycles: its own draw (seed); `ripple`: an 11 Hz ripple of its own drive train,
    healthy for this unit (labelled normal), that the other units do not have."""
    if fault != "none":
        return synthetic_recording(cycles, fault, 3.0, seed=seed, n_samples=SAMPLES)
    if not ripple:
        return synthetic_recording(cycles, seed=seed, n_samples=SAMPLES)
    rec = synthetic_recording(cycles, "belt", ripple, seed=seed, n_samples=SAMPLES)
    labels = {**rec.labels, "fault": np.full(cycles, "none"),
              "condition": np.full(cycles, "normal")}
    return Recording(rec.data, rec.channels, rec.sample_time, labels, rec.meta)


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    from threadpoolctl import threadpool_limits

    tmp = tmp_path_factory.mktemp("units")
    cfg = config(**{"spc.judge": "xbar_r", "spc.plot_cycles": 0})
    draws = {"cell3-arm01": (1, 0.0), "cell3-arm02": (2, RIPPLE), "cell3-arm03": (3, 0.0)}
    with threadpool_limits(1):  # no BLAS threads fighting over a busy machine's cores
        baselines = {u: run_baseline(_unit(seed, 20, ripple), cfg, tmp / u)
                     for u, (seed, ripple) in draws.items()}
    feeds = {"cell3-arm01": _unit(11, 6, 0.0),
             "cell3-arm02": _unit(12, 6, RIPPLE),
             "cell3-arm03": Recording.concat([_unit(13, 2, 0.0),
                                              _unit(14, 4, 0.0, fault="friction")])}
    return cfg, baselines, feeds


def _judge_parts(cfg, rec):
    rules = create_from_config("rules", dict(cfg.rules), "rules")
    settings = parse_settings(cfg.get("spc"))
    return rules, settings, channel_specs(list(rec.channel_names), rec)


def test_three_units_on_one_stream_each_against_its_own_baseline(fleet, tmp_path):
    cfg, baselines, feeds = fleet
    first = feeds["cell3-arm01"]
    rules, settings, specs = _judge_parts(cfg, first)
    verdict = unit_verdicts(baselines, rules, settings, specs, "delta_drv90l")
    units = tuple(baselines)
    session = create("session", "resident", live={"name": "twin", "batch": 100},
                     monitor={"quiet": True}, robot="delta_drv90l",
                     channels=first.channel_names, n_samples=SAMPLES,
                     sample_time=first.sample_time, feed=feeds, units=units)
    ctx = StageContext(stage="monitor", plugin="test", run_dir=tmp_path, quiet=True)
    out = session.run(verdict, lambda v: None, ctx)["summary"]
    lines = [json.loads(x) for x in (tmp_path / "verdicts.jsonl").read_text().splitlines()]
    by_unit = {u: [(v["cycle"], v["verdict"]) for v in lines if v.get("unit") == u]
               for u in units}
    assert by_unit["cell3-arm01"] == [(c, "normal") for c in range(6)]
    assert by_unit["cell3-arm02"] == [(c, "normal") for c in range(6)]
    # the faulty unit alarms from its first faulty cycle on
    assert by_unit["cell3-arm03"] == [(0, "normal"), (1, "normal")] + [
        (c, "alarm") for c in range(2, 6)]
    assert out["alarmed_units"] == ["cell3-arm03"]
    assert out["units"]["cell3-arm03"] == {"cycles_judged": 6, "alarmed_cycles": 4,
                                           "first_alarm_cycle": 2}
    assert out["cycles_judged"] == 18 and out["stream_events"] == 0
    assert all(v["published"] for v in lines if v["verdict"] == "alarm")
    # its own baseline is what keeps arm02 (its own ripple) normal: against arm01's it alarms
    foreign = cycle_verdict(_model(baselines["cell3-arm01"]), rules, settings, specs,
                            "delta_drv90l")
    from robodiag_live.assembler import Complete

    rec = feeds["cell3-arm02"]
    judged = [foreign(Complete("cell3-arm02", c, rec.data[c], 0.0, 0.0))["verdict"]
              for c in range(rec.n_cycles)]
    assert judged.count("alarm") == rec.n_cycles


def _model(bundle):
    from robodiag_spc.model import from_bundle

    return from_bundle(bundle)


def test_unit_lists_are_plain_names_without_repeats():
    assert unit_list(None) == [] and unit_list("a1") == ["a1"]
    assert unit_list(["cell3-arm01", "cell3-arm02"]) == ["cell3-arm01", "cell3-arm02"]
    with pytest.raises(ConfigError, match="not a plain unit name"):
        unit_list(["../etc"])
    with pytest.raises(ConfigError, match="listed twice"):
        unit_list(["a1", "a1"])
